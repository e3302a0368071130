"""Searching a skill's keyframes in physics: random search, then the walk's policy gradient.

A ``Family`` is a base ``SkillTable`` and the entries a parameter vector (D,) writes into
it: a joint angle at a keyframe (degrees; one value may drive several joints, e.g. both
front legs) or the time from the keyframe before (seconds), each with bounds and the
policy-gradient perturbation. ``play`` turns tables into the open-loop joint commands of
C MuJoCo's ``mujoco.rollout`` (a skill does not look at the sensors while it runs), late
by the scene's servo latency. ``search`` samples ``samples`` tables around the start,
then runs ``pg_propose`` / ``pg_update`` (Kohl & Stone; ``aibojax.learn.pg``) from the best
sample; every candidate of a round is scored in the same randomized worlds (common random
numbers), each round in fresh ones. The scores come from ``aibojax.learn.kick`` and
``aibojax.learn.getup``; ``train/learn_skills.py`` runs every family and writes the tables.
"""

from __future__ import annotations

import copy
import dataclasses
import os
from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from aibojax.io.skill_table import JOINT_NAMES, JOINT_RANGE_DEG, SkillTable
from aibojax.learn.pg import PGConfig, pg_init, pg_propose, pg_update
from aibojax.motion import skills as sk
from aibojax.robot import constants as C
from aibojax.sim.scene import Scene
from aibojax.sim.walk_world import delay_frames

TIME = "time"
HOLD = "hold_gait"
HOLD_WALK = "hold_walk"
_HOLDS = (HOLD, HOLD_WALK)


@dataclasses.dataclass(frozen=True)
class Entry:
    """One parameter: ``joints`` (names, one value for all) at keyframe ``keyframe``, or
    ``(TIME,)``: the seconds from keyframe ``keyframe - 1`` to it, or ``(HOLD, name)``: a
    grab table's hold-gait ellipse parameter ``name`` or ``"irc_x"``/``"irc_y"`` (its
    rotation centre; ``keyframe`` unused), or ``(HOLD_WALK, name)``: its hold walk's
    ellipse parameter ``name`` (``hold_gait.walk_params``). ``lower``/``upper`` bound it,
    ``epsilon`` is its policy-gradient perturbation."""

    keyframe: int
    joints: tuple[str, ...]
    lower: float
    upper: float
    epsilon: float


@dataclasses.dataclass(frozen=True)
class Family:
    """A base table and the entries a parameter vector writes into it."""

    base: SkillTable
    entries: tuple[Entry, ...]

    def start(self) -> np.ndarray:
        """(D,) the base table's own values, clipped into the bounds."""
        gaps = np.diff(self.base.times_s, prepend=0.0)
        vals = [gaps[e.keyframe] if e.joints == (TIME,)
                else _hold_value(self.base.hold_gait, e.joints) if e.joints[0] in _HOLDS
                else self.base.joints_deg[e.keyframe, JOINT_NAMES.index(e.joints[0])]
                for e in self.entries]
        return np.clip(vals, [e.lower for e in self.entries], [e.upper for e in self.entries])

    def table(self, theta: np.ndarray, description: str = "") -> SkillTable:
        """The base table with ``theta`` (D,) written in (joint angles clipped to the joint
        ranges); other keyframes keep their values."""
        joints = self.base.joints_deg.copy()
        gaps = np.diff(self.base.times_s, prepend=0.0)
        hold = copy.deepcopy(self.base.hold_gait)
        for e, v in zip(self.entries, np.asarray(theta, np.float64), strict=True):
            if e.joints == (TIME,):
                gaps[e.keyframe] = v
            elif e.joints[0] in _HOLDS:
                _set_hold_value(hold, e.joints, float(v))
            else:
                for name in e.joints:
                    j = JOINT_NAMES.index(name)
                    joints[e.keyframe, j] = np.clip(v, *JOINT_RANGE_DEG[j])
        return dataclasses.replace(self.base, times_s=np.cumsum(gaps), joints_deg=joints,
                                   hold_gait=hold,
                                   description=description or self.base.description)

    def pg_config(self, num_policies: int) -> PGConfig:
        return PGConfig(lower=tuple(e.lower for e in self.entries),
                        upper=tuple(e.upper for e in self.entries),
                        epsilon=tuple(e.epsilon for e in self.entries),
                        num_policies=num_policies, step_size=1.0)


_IRC = {"irc_x": 0, "irc_y": 1}


def _hold_value(hold: dict, joints: tuple[str, ...]) -> float:
    if joints[0] == HOLD_WALK:
        return hold["walk_params"][joints[1]]
    name = joints[1]
    return hold["irc_m"][_IRC[name]] if name in _IRC else hold["params"][name]


def _set_hold_value(hold: dict, joints: tuple[str, ...], value: float) -> None:
    name = joints[1]
    if joints[0] == HOLD_WALK:
        hold["walk_params"][name] = value
    elif name in _IRC:
        hold["irc_m"][_IRC[name]] = value
    else:
        hold["params"][name] = value


def mirrored(table: SkillTable, name: str) -> SkillTable:
    """``table`` mirrored left-right (``skills.mirror_pose``) under a new name."""
    joints = np.asarray(sk.mirror_pose(jnp.asarray(table.joints_deg)), np.float64)
    return dataclasses.replace(table, name=name, joints_deg=joints)


def controls(table: SkillTable, frames: int, latency_frames: int = 0) -> np.ndarray:
    """(frames, 17) joint commands (rad) the servos act on when ``table`` plays from frame
    0 (the controller's interpolation, ``skills.skill_targets``), ``latency_frames`` late
    (the stand before)."""
    bank = sk.SkillBank.from_tables(dict.fromkeys(sk.SKILL_NAMES, table), played={})
    t = jnp.arange(frames, dtype=jnp.float32) * C.CONTROL_DT
    q = jax.vmap(lambda ti: sk.skill_targets(bank, 0, ti))(t)[:, :17]
    stand = jnp.asarray(np.deg2rad(table.joints_deg[0, :17]), jnp.float32)
    return np.asarray(delay_frames(q, stand, latency_frames), np.float64)


def play(scene: Scene, tables: Sequence[SkillTable], state: np.ndarray,
         frames: int) -> np.ndarray:
    """Play each table open loop from the (W, nstate) FULLPHYSICS start states; returns
    the final states (P * W, nstate), table-major."""
    ctrl = np.concatenate([np.repeat(controls(t, frames, scene.latency_frames)[None],
                                     len(state), 0) for t in tables])
    ctrl = np.repeat(ctrl, scene.substeps, axis=1)
    datas = [mujoco.MjData(scene.model) for _ in range(os.cpu_count() or 1)]
    states, _ = mj_rollout.rollout(scene.model, datas, np.tile(state, (len(tables), 1)), ctrl)
    return states[:, -1]


Evaluate = Callable[[list[SkillTable], int], np.ndarray]  # (tables, seed) -> (P,) scores


def search(family: Family, evaluate: Evaluate, samples: int, iterations: int,
           num_policies: int, seed: int, spread: float = 4.0,
           progress: Callable[[str], None] = print) -> tuple[np.ndarray, list[dict]]:
    """Random search, then policy gradient; returns the best evaluated parameters and a
    log per round. Samples are uniform within ``spread`` perturbations of the start
    (clipped to the bounds); ``evaluate(tables, seed)`` scores tables in the worlds of
    ``seed``. The gradient stage's best is the best current policy it evaluated."""
    config = family.pg_config(num_policies)
    lo, hi = np.array(config.lower), np.array(config.upper)
    eps = np.array(config.epsilon)
    rng = np.random.default_rng(seed)
    start = family.start()
    cands = np.clip(start + rng.uniform(-spread, spread, (samples, len(start))) * eps, lo, hi)
    cands = np.concatenate([start[None], cands])
    log, best, best_score = [], start, -np.inf
    chunk = max(num_policies + 1, 1)
    for c in range(0, len(cands), chunk):
        scores = evaluate([family.table(t) for t in cands[c : c + chunk]], seed)
        k = int(np.argmax(scores))
        if scores[k] > best_score:
            best, best_score = cands[c + k], float(scores[k])
        log.append({"stage": "random", "round": c // chunk, "best_score": best_score})
        progress(f"random {c + len(scores)}/{len(cands)}: best {best_score:.3f}")
    state = pg_init(jax.random.key(seed), jnp.asarray(best, jnp.float32), config)
    propose = jax.jit(lambda s: pg_propose(s, config))
    update = jax.jit(lambda s, p, sc: pg_update(s, config, p, sc))
    for it in range(iterations):
        proposal = propose(state)
        thetas = np.asarray(proposal.thetas, np.float64)
        scores = evaluate([family.table(t) for t in thetas], seed + 1 + it)
        state, _ = update(state, proposal, jnp.asarray(scores, jnp.float32))
        log.append({"stage": "gradient", "round": it, "score": float(scores[0])})
        progress(f"gradient {it + 1}/{iterations}: current {scores[0]:.3f}")
    if iterations:
        best = np.asarray(state.best_theta, np.float64)
    return best, log
