"""Blocking skills played from joint tables (Impossibles 2007 report, section 6.2).

The skill names are the one list that strategy (its kicks) and motion share: kick index
``k`` of ``aibojax.strategy.behaviors.KICKS`` is skill ``k`` here (``KICK_NAMES`` are the
first six skills), ``NO_KICK`` (-1) asks for none. ``SkillBank`` packs the tables of
``assets/skills`` into padded arrays so ``skill_targets`` is a jittable lookup.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.io.skill_table import INTERPOLATIONS, NUM_JOINTS, SkillTable, load_skill_tables
from aibojax.motion.walk import DEFAULT_VECTOR, PARAM_NAMES

SKILLS_DIR = Path(__file__).resolve().parents[2] / "assets" / "skills"
# The strategy layer's kick names, in its KICKS order; skill k plays kick k.
KICK_NAMES = ("straight", "left", "right", "head", "chest", "block")
NO_KICK = -1
SKILL_NAMES = (
    "kick_forward", "kick_left", "kick_right", "kick_head", "kick_chest", "block",
    "getup_front", "getup_back", "getup_side", "grab",
)
(KICK_FORWARD, KICK_LEFT, KICK_RIGHT, KICK_HEAD, KICK_CHEST, BLOCK, GETUP_FRONT,
 GETUP_BACK, GETUP_SIDE, GRAB) = range(len(SKILL_NAMES))
NUM_SKILLS = len(SKILL_NAMES)
# Tables that play a skill in place of the one of its own name: the learned forward kick
# (``aibojax.learn.kick``) replaces the hand-designed one.
PLAYED_TABLES = {"kick_forward": "kick_forward_learned"}


@dataclasses.dataclass(frozen=True, eq=False)
class SkillBank:
    """All skills as padded arrays (static data; closed over by jitted code).

    times (S, K) s, padded past the end; joints (S, K, 18) rad; duration (S,) s;
    interpolation (S,) int index into ``INTERPOLATIONS``; hold_params (12,) the ellipse
    (``walk.PARAM_NAMES`` order) and hold_irc (2,) m the rotation centre of the walk that
    turns holding the ball (the grab table's ``hold_gait``; without one, the default
    ellipse about ``HOLD_IRC``); hold_walk_params (12,) or None: the ellipse of the walk
    straight ahead holding the ball (``hold_gait.walk_params``; None: the walk's own).
    """

    times: np.ndarray
    joints: np.ndarray
    duration: np.ndarray
    interpolation: np.ndarray
    hold_params: np.ndarray = dataclasses.field(default_factory=DEFAULT_VECTOR.copy)
    hold_irc: np.ndarray = dataclasses.field(
        default_factory=lambda: np.asarray(HOLD_IRC, np.float32))
    hold_walk_params: np.ndarray | None = None

    @classmethod
    def from_tables(cls, tables: dict[str, SkillTable],
                    played: dict[str, str] | None = None) -> SkillBank:
        """Pack ``tables`` by name; ``played`` (default ``PLAYED_TABLES``) maps a skill to
        the table that plays it, where that table exists."""
        played = PLAYED_TABLES if played is None else played
        tables = {n: tables.get(played.get(n, n), tables.get(n)) for n in SKILL_NAMES}
        missing = [n for n in SKILL_NAMES if tables[n] is None]
        if missing:
            raise ValueError(f"skill tables missing: {missing}")
        k = max(len(tables[n].times_s) for n in SKILL_NAMES)
        times = np.zeros((NUM_SKILLS, k), np.float32)
        joints = np.zeros((NUM_SKILLS, k, NUM_JOINTS), np.float32)
        for s, name in enumerate(SKILL_NAMES):
            t, q = tables[name].times_s, np.deg2rad(tables[name].joints_deg)
            pad = k - len(t)
            # Padding repeats the last keyframe at later times: the pose holds.
            times[s] = np.concatenate([t, t[-1] + 1.0 + np.arange(pad)])
            joints[s] = np.concatenate([q, np.repeat(q[-1:], pad, 0)])
        return cls(times, joints,
                   np.array([tables[n].duration for n in SKILL_NAMES], np.float32),
                   np.array([INTERPOLATIONS.index(tables[n].interpolation)
                             for n in SKILL_NAMES], np.int32),
                   *hold_gait_arrays(tables["grab"]), hold_walk_array(tables["grab"]))

    @classmethod
    def load(cls, directory: str | Path = SKILLS_DIR,
             played: dict[str, str] | None = None) -> SkillBank:
        return cls.from_tables(load_skill_tables(directory), played)


def hold_gait_arrays(grab: SkillTable) -> tuple[np.ndarray, np.ndarray]:
    """(12,) ellipse parameters and (2,) rotation centre (m) of the grab table's
    ``hold_gait`` (defaults without one); raises ``ValueError`` naming the parameters when
    they are not the walk's."""
    if grab.hold_gait is None:
        return DEFAULT_VECTOR.copy(), np.asarray(HOLD_IRC, np.float32)
    return (_ellipse(grab, "params"), np.asarray(grab.hold_gait["irc_m"], np.float32))


def hold_walk_array(grab: SkillTable) -> np.ndarray | None:
    """(12,) ellipse of the walk straight ahead holding the ball (the grab table's
    ``hold_gait.walk_params``), or None without one."""
    if grab.hold_gait is None or "walk_params" not in grab.hold_gait:
        return None
    return _ellipse(grab, "walk_params")


def _ellipse(grab: SkillTable, field: str) -> np.ndarray:
    params = grab.hold_gait[field]
    if set(params) != set(PARAM_NAMES):
        raise ValueError(f"skill table {grab.name!r}: field 'hold_gait.{field}' has "
                         f"{sorted(params)}, expected the walk's {list(PARAM_NAMES)}")
    return np.array([params[n] for n in PARAM_NAMES], np.float32)


# Left-right mirror of an 18-joint pose: swap the left and right legs, negate the pans.
MIRROR_INDEX = np.array([3, 4, 5, 0, 1, 2, 9, 10, 11, 6, 7, 8, 12, 13, 14, 15, 16, 17])
MIRROR_SIGN = np.ones(NUM_JOINTS, np.float32)
MIRROR_SIGN[[13, 16]] = -1.0  # head pan, tail pan


def mirror_pose(q: jax.Array) -> jax.Array:
    """(..., 18) pose mirrored left-right (J1-J3 signs are the same on both sides)."""
    return q[..., MIRROR_INDEX] * MIRROR_SIGN


def skill_targets(bank: SkillBank, skill: jax.Array, t: jax.Array,
                  mirror: jax.Array | bool = False) -> jax.Array:
    """(18,) joint targets (rad) of skill ``skill`` () int at time ``t`` () s into it,
    mirrored left-right where ``mirror`` (the side get-up is designed for the right side
    down and played mirrored for the left)."""
    times = jnp.asarray(bank.times)[skill]
    joints = jnp.asarray(bank.joints)[skill]
    k = jnp.clip(jnp.searchsorted(times, t, side="right") - 1, 0, times.shape[0] - 2)
    alpha = jnp.clip((t - times[k]) / (times[k + 1] - times[k]), 0.0, 1.0)
    mode = jnp.asarray(bank.interpolation)[skill]
    alpha = jnp.where(mode == INTERPOLATIONS.index("cosine"), 0.5 - 0.5 * jnp.cos(jnp.pi * alpha),
                      jnp.where(mode == INTERPOLATIONS.index("step"), 0.0, alpha))
    q = joints[k] + alpha * (joints[k + 1] - joints[k])
    return jnp.where(mirror, mirror_pose(q), q)

# Where the ball must lie for a kick (the report's Figure 6-3, "ready to kick"): (x, y)
# metres in the body frame (origin between the shoulders), as the kick was designed.
BALL_READY = {KICK_FORWARD: (0.13, 0.10), KICK_LEFT: (0.12, 0.13), KICK_RIGHT: (0.12, -0.13),
              GRAB: (0.13, 0.0)}
# The direction (degrees, body frame, left positive) each kick is meant to send the ball,
# as the strategy layer's kick table has it.
KICK_DIRECTION_DEG = {KICK_FORWARD: 0.0, KICK_LEFT: 45.0, KICK_RIGHT: -45.0}
# Turning while holding the ball rotates about it (the report's section 6.1.2: rotation
# with the ball about the instantaneous rotation centre): the centre (body frame, m) of a
# grab table without a learned ``hold_gait``, about where the held ball lies.
HOLD_IRC = (0.25, 0.0)
