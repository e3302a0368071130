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

The hold walk (``hold_gait.walk_params``: the ellipse of the walk straight ahead holding
the ball) is searched the same way over the same ellipse parameters, each candidate
playing the grab and a walk ahead at full speed (``skill_eval.hold_walk``), scored by

    score = mean(kept_distance - min(chin_max, CHIN_CAP))

(the metres walked before the ball first leaves 10 cm of the chin, minus the ball's
largest distance from the chin). ``train/learn_skills.py --skills grab`` and
``--skills grab_walk`` run the searches and write ``grab.json``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from aibojax.io.skill_table import SkillTable
from aibojax.learn.keyframes import HOLD, HOLD_WALK, Entry, Family
from aibojax.motion import skills as sk
from aibojax.motion import walk
from aibojax.motion.controller import MotionController
from aibojax.sim.scene import Scene
from aibojax.sim.skill_eval import (
    HoldTurn,
    HoldWalk,
    hold_turn,
    hold_walk,
    place_robot_behind_ball,
)

CHIN_WEIGHT = 3.0  # per metre of the ball's largest distance from the chin
CHIN_CAP = 0.3  # m: a ball farther away is lost anyway
SUCCESS_WEIGHT = 1.0
WALK_REACH = 0.10  # m: the hold walk keeps the ball this close to the chin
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


def hold_walk_family(base: SkillTable) -> Family:
    """The hold walk of the grab table ``base`` (its ``hold_gait.walk_params``, or the
    walk's default ellipse) as search entries; ``base`` keeps its turn's hold gait."""
    if base.hold_gait is None:
        base = hold_family(base).base
    if "walk_params" not in base.hold_gait:
        base = dataclasses.replace(base, hold_gait={
            **base.hold_gait,
            "walk_params": dict(zip(walk.PARAM_NAMES, walk.DEFAULT_VECTOR.tolist(),
                                    strict=True))})
    return Family(base, tuple(
        Entry(0, (HOLD_WALK, n), float(walk.LOWER[i]), float(walk.UPPER[i]),
              float(walk.EPSILON[i]))
        for i, n in enumerate(walk.PARAM_NAMES) if n in HOLD_SEARCHED))


def hold_arrays(tables: list[SkillTable], with_walk: bool = False) -> np.ndarray:
    """(P, 14) each grab table's hold ellipse (12) and rotation centre (2); with
    ``with_walk`` (P, 26): then its hold walk's ellipse (12; the walk's default without
    one)."""
    def one(t: SkillTable) -> np.ndarray:
        parts = list(sk.hold_gait_arrays(t))
        if with_walk:
            ahead = sk.hold_walk_array(t)
            parts.append(walk.DEFAULT_VECTOR if ahead is None else ahead)
        return np.concatenate(parts)
    return np.stack([one(t) for t in tables])


def hold_scores(out: HoldTurn, policies: int) -> np.ndarray:
    """(P,) score of each of ``policies`` candidates from their outcomes (P * W worlds,
    candidate-major)."""
    turn = np.minimum(out.turn, np.pi) / np.pi
    chin = np.minimum(out.chin_max, CHIN_CAP)
    per_world = (turn - CHIN_WEIGHT * chin).reshape(policies, -1)
    return per_world.mean(1) + SUCCESS_WEIGHT * out.kept().reshape(policies, -1).mean(1)


def hold_walk_scores(out: HoldWalk, policies: int) -> np.ndarray:
    """(P,) score of each of ``policies`` candidates walking ahead with the ball (P * W
    worlds, candidate-major)."""
    per_world = out.kept_distance - np.minimum(out.chin_max, CHIN_CAP)
    return per_world.reshape(policies, -1).mean(1)


def hold_evaluator(scene: Scene, controller: MotionController, worlds: int,
                   walking: bool = False):
    """``evaluate(tables, seed) -> (P,)`` for ``keyframes.search``: every candidate grab
    table's hold gait (the turn, or with ``walking`` the hold walk) in the same ``worlds``
    worlds of ``seed``."""
    bx, by = sk.BALL_READY[sk.GRAB]

    def evaluate(tables: list[SkillTable], seed: int) -> np.ndarray:
        qpos = place_robot_behind_ball(scene, np.random.default_rng(seed), worlds, bx, by)
        holds = np.repeat(hold_arrays(tables, walking), worlds, 0)
        qpos = np.tile(qpos, (len(tables), 1))
        if walking:
            out = hold_walk(scene, controller, qpos, holds, reach=WALK_REACH)
            return hold_walk_scores(out, len(tables))
        return hold_scores(hold_turn(scene, controller, qpos, holds), len(tables))

    return evaluate
