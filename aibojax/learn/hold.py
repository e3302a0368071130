"""Learning the walk that turns holding the ball (Impossibles 2007 report, section 6.1.2:
"rotating while holding the ball under the chin ... the parameters for ellipse can be also
learned") with ``aibojax.learn.keyframes.search``.

The searched entries are the grab table's ``hold_gait``: the hold ellipse (``HOLD_SEARCHED``
of the walk's parameters) and the rotation centre's distance ahead. Each candidate plays
the grab and a full-rate left turn holding the ball (``skill_eval.hold_turn``) in the same
randomized worlds (the ball at the grab's ready position jittered by 1 cm, the robot's yaw
by 3 degrees), scored by

    score = mean(min(turn, pi) / pi - CHIN_WEIGHT min(chin_max, CHIN_CAP))
            + SUCCESS_WEIGHT * rate(turned 180 degrees, ball within 10 cm of the chin)

``train/learn_skills.py --skills grab`` runs the search and writes ``grab.json``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aibojax.io.skill_table import SkillTable
from aibojax.learn.keyframes import HOLD, Entry, Family
from aibojax.motion import skills as sk
from aibojax.motion import walk
from aibojax.motion.controller import MotionController
from aibojax.sim.scene import Scene
from aibojax.sim.skill_eval import HoldTurn, hold_turn, place_robot_behind_ball

CHIN_WEIGHT = 3.0  # per metre of the ball's largest distance from the chin
CHIN_CAP = 0.3  # m: a ball farther away is lost anyway
SUCCESS_WEIGHT = 1.0
HOLD_SEARCHED = ("a_front", "b_front", "x0_front", "y0_front", "z0_front", "a_rear",
                 "b_rear", "x0_rear", "z0_rear", "period", "ground_fraction")
IRC_RANGE = (0.05, 0.4)  # m ahead of the shoulders
IRC_EPSILON = 0.015


def hold_family(base: SkillTable) -> Family:
    """The hold gait of the grab table ``base`` (its ``hold_gait``, or the default
    ellipse about ``skills.HOLD_IRC``) as search entries."""
    if base.hold_gait is None:
        params, irc = sk.hold_gait_arrays(base)
        base = dataclasses.replace(base, hold_gait={
            "params": dict(zip(walk.PARAM_NAMES, params.tolist(), strict=True)),
            "irc_m": irc.tolist()})
    entries = [Entry(0, (HOLD, n), float(walk.LOWER[i]), float(walk.UPPER[i]),
                     float(walk.EPSILON[i]))
               for i, n in enumerate(walk.PARAM_NAMES) if n in HOLD_SEARCHED]
    entries.append(Entry(0, (HOLD, "irc_x"), *IRC_RANGE, IRC_EPSILON))
    return Family(base, tuple(entries))


def hold_arrays(tables: list[SkillTable]) -> np.ndarray:
    """(P, 14) each grab table's hold ellipse (12) and rotation centre (2)."""
    return np.stack([np.concatenate(sk.hold_gait_arrays(t)) for t in tables])


def hold_scores(out: HoldTurn, policies: int) -> np.ndarray:
    """(P,) score of each of ``policies`` candidates from their outcomes (P * W worlds,
    candidate-major)."""
    turn = np.minimum(out.turn, np.pi) / np.pi
    chin = np.minimum(out.chin_max, CHIN_CAP)
    per_world = (turn - CHIN_WEIGHT * chin).reshape(policies, -1)
    return per_world.mean(1) + SUCCESS_WEIGHT * out.kept().reshape(policies, -1).mean(1)


def hold_evaluator(scene: Scene, controller: MotionController, worlds: int):
    """``evaluate(tables, seed) -> (P,)`` for ``keyframes.search``: every candidate grab
    table's hold gait in the same ``worlds`` worlds of ``seed``."""
    bx, by = sk.BALL_READY[sk.GRAB]

    def evaluate(tables: list[SkillTable], seed: int) -> np.ndarray:
        qpos = place_robot_behind_ball(scene, np.random.default_rng(seed), worlds, bx, by)
        holds = np.repeat(hold_arrays(tables), worlds, 0)
        out = hold_turn(scene, controller, np.tile(qpos, (len(tables), 1)), holds)
        return hold_scores(out, len(tables))

    return evaluate
