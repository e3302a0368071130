"""The motion controller: one robot's joint targets each 8 ms frame from a ``Command``.

A per-robot state machine (Impossibles 2007 report, chapter 6 and chapter 2):

* **walk** (non-blocking): the command's direction, speed fraction and turn fraction
  become a body velocity ``(vx, vy, omega)`` through the walk limits (forward, backward,
  sideways m/s, turn rad/s); ``gait_fn`` turns it into ellipse parameters and a walk
  command, and the legs follow the elliptical locus. A zero command stands.
* **skill** (blocking, section 6.2): a kick index (``aibojax.motion.skills``) starts a
  skill table; until it ends every new command is ignored.
* **get-up** (chapter 2: "standing back to normal position in the case of falling down
  ... is determined automatically"): when the body's z axis tilts more than 60 degrees the
  get-up skill for the fall (front, back or side) starts, whatever else was running.
* **grab** (section 6.1.2): ``owns_ball`` first plays the grab skill (chin over the
  ball); while it stays set the head holds the ball and the legs walk and turn, the turn
  with the grab table's learned hold ellipse about its rotation centre at the held ball
  (``SkillBank.hold_params``, ``hold_irc``), the walk ahead with its learned hold-walk
  ellipse (``SkillBank.hold_walk_params``).
* **head** (section 6.4): with a look target the head follows ``look_at``; when the
  target is beyond the head's reach the body turns toward it. Else the head pans to
  ``command.head_pan`` at the standing tilt and nod.

Everything is pure and unbatched (vmap over robots and worlds); ``gait_fn`` and the
skill bank are static. Outputs: (18,) radians in ``aibojax.io.skill_table.JOINT_NAMES``
order (12 legs, tilt/pan/nod, tail tilt/pan, mouth); outside skills rate-limited to the
Sony joint speeds.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from aibojax.io.walk_table import load_walk_table
from aibojax.motion import omni
from aibojax.motion import skills as sk
from aibojax.motion.walk import WalkCommand, WalkParams, walk_targets
from aibojax.robot import constants as C
from aibojax.robot.head import look_at
from aibojax.types import Command

GaitFn = Callable[[jax.Array], tuple[WalkParams, WalkCommand]]
FALL_UP_Z = 0.5  # body z axis more than 60 degrees from vertical is a fall
STAND_DEG = np.array([25.0, 8.0, 50.0, 25.0, 8.0, 50.0, 28.0, 8.0, 45.0, 28.0, 8.0, 45.0,
                      -30.0, 0.0, 30.0, 20.0, 0.0, -3.0])
STAND = np.deg2rad(STAND_DEG).astype(np.float32)  # (18,) the ers7.xml standing keyframe
MAX_STEP = np.concatenate([np.tile(C.LEG_JOINT_MAX_SPEED, 4), C.HEAD_JOINT_MAX_SPEED,
                           [4.0, 4.0, 4.0]]).astype(np.float32) * C.CONTROL_DT
# Nominal limits for ``default_gait_fn`` (the default ellipse, not learned): forward,
# backward, sideways (m/s), turn (rad/s). A walk table's measured limits replace them.
DEFAULT_WALK_LIMITS = np.array([0.20, 0.15, 0.12, 1.5], np.float32)
# Turn rate (rad/s) while the look target is beyond the head's reach. The learned walk
# follows turn rates up to about 1.1 rad/s in C MuJoCo (turn fraction 0.2 of its 5.3
# rad/s table limit); at larger fractions its strides alias under the joint speed limits
# and the robot turns slowly, often the wrong way.
HEAD_TURN_RATE = 1.0
WALK, SKILL = 0, 1


@struct.dataclass
class MotionState:
    """mode () int32 (WALK | SKILL); skill () int32; skill_t () s into the skill;
    walk_phase () cycles of the gait in [0, 1) (integrated, so that a command changing
    the gait's period moves on from where the legs are); holding () bool, the ball is
    under the chin;
    mirror () bool, the skill plays mirrored left-right (a side get-up from the left side);
    targets (18,) rad, the last output (for the rate limit)."""

    mode: jax.Array
    skill: jax.Array
    skill_t: jax.Array
    walk_phase: jax.Array
    holding: jax.Array
    mirror: jax.Array
    targets: jax.Array


@struct.dataclass
class MotionInfo:
    """velocity (3,) commanded (vx, vy, omega); fallen () bool; look_reachable () bool;
    accepted () bool: the command was obeyed (False while a skill blocks it)."""

    velocity: jax.Array
    fallen: jax.Array
    look_reachable: jax.Array
    accepted: jax.Array


def command_velocity(command: Command, limits: jax.Array) -> jax.Array:
    """(3,) body velocity (vx, vy m/s, omega rad/s) of a command under ``limits`` (4,)
    (max forward, backward, sideways m/s, turn rad/s): the speed fraction scales the
    elliptical envelope of the limits in the commanded direction."""
    c, s = jnp.cos(command.direction), jnp.sin(command.direction)
    ax = jnp.where(c >= 0, limits[0], limits[1])
    # Largest speed along (c, s) inside the ellipse with semi-axes ax, limits[2].
    reach = 1.0 / jnp.sqrt((c / ax) ** 2 + (s / limits[2]) ** 2)
    speed = jnp.clip(command.speed, 0.0, 1.0) * reach
    return jnp.stack([speed * c, speed * s, jnp.clip(command.turn, -1.0, 1.0) * limits[3]])


def default_gait_fn(velocity: jax.Array, limits: jax.Array = DEFAULT_WALK_LIMITS):
    """The default ellipse (``WalkParams.default``) steered toward ``velocity`` (3,):
    Theta = atan2(vy, vx), speed the fraction of the nominal limit, turn the share of
    omega. Not learned: a stand-in until a walk table's lookup is wired in."""
    limits = jnp.asarray(limits)
    vx, vy, omega = velocity[0], velocity[1], velocity[2]
    theta = jnp.arctan2(vy, vx)
    c, s = jnp.cos(theta), jnp.sin(theta)
    ax = jnp.where(c >= 0, limits[0], limits[1])
    reach = 1.0 / jnp.sqrt((c / ax) ** 2 + (s / limits[2]) ** 2)
    lin = jnp.clip(jnp.hypot(vx, vy) / reach, 0.0, 1.0)
    rot = jnp.clip(omega / limits[3], -1.0, 1.0)
    total = jnp.maximum(lin + jnp.abs(rot), 1e-6)
    cmd = WalkCommand(theta=theta, speed=jnp.clip(total, 0.0, 1.0), backward=0.0,
                      turn=rot / total, irc=jnp.zeros(2))
    return WalkParams.default(), cmd


def fall_skill(body_rot: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Whether the body has fallen, which get-up skill, and whether to mirror it, from its
    (3, 3) world rotation: on its back (z axis down), on its front (x axis down: nose
    first) or on a side (mirrored when the left side is down)."""
    up = body_rot[2]  # world z expressed along the body axes: row 2 of world_from_body
    fallen = up[2] < FALL_UP_Z
    skill = jnp.where(up[2] < -FALL_UP_Z, sk.GETUP_BACK,
                      jnp.where(-up[0] > jnp.abs(up[1]), sk.GETUP_FRONT, sk.GETUP_SIDE))
    return fallen, skill, (skill == sk.GETUP_SIDE) & (up[1] < 0)


@dataclasses.dataclass(frozen=True, eq=False)
class MotionController:
    """Static parts of the controller: the skill bank, the walk and its limits.

    ``gait_fn(velocity (3,)) -> (WalkParams, WalkCommand)``: for a learned walk pass
    ``functools.partial(aibojax.motion.omni.gait_for_velocity, lookup)`` and its
    ``walk_limits(lookup)`` as ``limits``.
    """

    bank: sk.SkillBank
    gait_fn: GaitFn = default_gait_fn
    limits: np.ndarray = dataclasses.field(default_factory=lambda: DEFAULT_WALK_LIMITS)

    def init(self) -> MotionState:
        return MotionState(mode=jnp.int32(WALK), skill=jnp.int32(0), skill_t=jnp.float32(0),
                           walk_phase=jnp.float32(0), holding=jnp.bool_(False),
                           mirror=jnp.bool_(False), targets=jnp.asarray(STAND))

    def step(self, state: MotionState, command: Command, body_pose: jax.Array,
             look_target: jax.Array | None = None, look_valid: jax.Array | bool = False
             ) -> tuple[MotionState, jax.Array, MotionInfo]:
        """One 8 ms frame.

        Args:
          state: the controller state.
          command: this frame's ``Command`` (ignored while a blocking skill runs).
          body_pose: (4, 4) world_from_body of the robot (measured), for fall detection
            and ``Look``.
          look_target: (2,) world-frame ground point to look at (metres), used where
            ``look_valid``.

        Returns the new state, (18,) joint targets (rad) and ``MotionInfo``.
        """
        dt = jnp.float32(C.CONTROL_DT)
        bank = self.bank
        duration = jnp.asarray(bank.duration)
        busy = (state.mode == SKILL) & (state.skill_t < duration[state.skill])
        fallen, getup, getup_mirror = fall_skill(body_pose[:3, :3])
        in_getup = busy & (state.skill >= sk.GETUP_FRONT) & (state.skill <= sk.GETUP_SIDE)
        # Decide what starts: a get-up beats everything; a command only when not busy.
        kick = jnp.asarray(command.kick, jnp.int32)
        wants_kick = (kick >= 0) & (kick < len(sk.KICK_NAMES))
        owns = jnp.asarray(command.owns_ball, bool)
        wants_grab = owns & ~state.holding
        start_getup = fallen & ~in_getup
        start_cmd = ~busy & ~fallen & (wants_kick | wants_grab)
        new_skill = jnp.where(start_getup, getup, jnp.where(wants_kick, kick, sk.GRAB))
        start = start_getup | start_cmd
        skill = jnp.where(start, new_skill, state.skill)
        mirror = jnp.where(start, start_getup & getup_mirror, state.mirror)
        skill_t = jnp.where(start, 0.0, state.skill_t + jnp.where(busy, dt, 0.0))
        running = start | (busy & (skill_t < duration[skill]))
        finished_grab = busy & ~running & (state.skill == sk.GRAB)
        # Any other skill drops the ball; clearing owns_ball releases it.
        holding = owns & ~(start & (skill != sk.GRAB)) & (state.holding | finished_grab)
        accepted = ~busy & ~start_getup

        # Walking (also while holding the ball); the look may take over the turn.
        if look_target is None:
            look_target = jnp.zeros(2, jnp.float32)
        head, reach = look_at(jnp.asarray(look_target, jnp.float32), body_pose)
        look = jnp.asarray(look_valid, bool) & ~holding
        p_body = body_pose[:3, :3].T @ (jnp.concatenate([look_target, jnp.zeros(1)])
                                        - body_pose[:3, 3])
        head_turn = jnp.minimum(1.0, HEAD_TURN_RATE / jnp.asarray(self.limits)[3])
        turn = jnp.where(look & ~reach, head_turn * jnp.sign(p_body[1]), command.turn)
        velocity = command_velocity(command.replace(turn=turn), jnp.asarray(self.limits))
        moving = (jnp.abs(velocity) > 1e-6).any()
        params, wcmd = self.gait_fn(velocity)
        # Holding the ball, the robot turns about the ball with the grab's learned hold
        # ellipse, mixed by the stride's rotation share with the ellipse of the learned
        # hold walk (the walk's own without one): a pure turn is the hold gait, a straight
        # dribble the hold walk.
        share = jnp.where(holding, jnp.abs(wcmd.turn), 0.0)
        ahead = params.to_vector()
        if bank.hold_walk_params is not None:
            ahead = jnp.where(holding, jnp.asarray(bank.hold_walk_params), ahead)
        params = WalkParams.from_vector((1.0 - share) * ahead
                                        + share * jnp.asarray(bank.hold_params))
        wcmd = wcmd.replace(irc=jnp.where(holding, jnp.asarray(bank.hold_irc), wcmd.irc))
        # The phase advances by this frame's share of the current period: the walk's
        # ``t / period`` on an absolute clock would jump by walk time x the change of
        # 1 / period whenever the command moves between learned cells (their periods
        # are 0.24-0.34 s), and the legs would stumble at every change of command.
        walk_phase = jnp.where(moving, jnp.mod(state.walk_phase + dt / params.period, 1.0),
                               0.0)
        legs, _ = walk_targets(params, wcmd, walk_phase * params.period)
        stand = jnp.asarray(STAND)
        legs = jnp.where(moving, legs, stand[:12])
        hold_pose = jnp.asarray(bank.joints)[sk.GRAB, -1]
        pan_head = jnp.stack([stand[12], jnp.clip(command.head_pan, *C.HEAD_JOINT_RANGE[1]),
                              stand[14]])
        head = jnp.where(look, head, pan_head)
        walk_pose = jnp.concatenate([legs, head, stand[15:]])
        walk_pose = jnp.where(holding, walk_pose.at[12:].set(hold_pose[12:]), walk_pose)
        skill_pose = sk.skill_targets(bank, skill, skill_t, mirror)
        # Walking and the head follow the Sony joint speeds; a skill plays its table as
        # designed (kicks need the full servo speed).
        step = jnp.asarray(MAX_STEP)
        limited = state.targets + jnp.clip(walk_pose - state.targets, -step, step)
        target = jnp.where(running, skill_pose, limited)
        new = MotionState(mode=jnp.where(running, SKILL, WALK).astype(jnp.int32),
                          skill=skill.astype(jnp.int32), skill_t=skill_t.astype(jnp.float32),
                          walk_phase=walk_phase.astype(jnp.float32), holding=holding,
                          mirror=mirror, targets=target.astype(jnp.float32))
        return new, target, MotionInfo(velocity, fallen, reach, accepted)


def idle_command(**fields) -> Command:
    """A standing ``Command`` (no walk, no kick), with ``fields`` overridden."""
    f = jnp.float32(0.0)
    base = dict(direction=f, speed=f, turn=f, owns_ball=jnp.bool_(False), head_pan=f,
                kick=jnp.int32(sk.NO_KICK), kick_angle=f, role=jnp.int32(0),
                looking=jnp.bool_(False))
    base.update({k: jnp.asarray(v, base[k].dtype) for k, v in fields.items()})
    return Command(**base)


def learned_controller(table_path: str | Path = omni.DEFAULT_WALK_TABLE,
                       walk_type: str | None = None,
                       bank: sk.SkillBank | None = None) -> MotionController:
    """The controller walking with a learned walk table (default: the shipped
    ``assets/walk_table.json``) through ``omni.gait_for_velocity`` and its limits."""
    lookup = omni.walk_lookup(load_walk_table(table_path), walk_type)
    return MotionController(bank=bank or sk.SkillBank.load(),
                            gait_fn=functools.partial(omni.gait_for_velocity, lookup),
                            limits=np.asarray(omni.walk_limits(lookup)))
