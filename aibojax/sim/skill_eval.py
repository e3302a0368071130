"""Closed-loop motion in the one-robot scene through C MuJoCo: the motion controller
decides each 8 ms frame from the measured body pose, ``mujoco.rollout`` steps all worlds
on CPU threads. The fast CPU path for skill tests and kick learning.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
from collections.abc import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from aibojax.motion.controller import MotionController, MotionState, idle_command
from aibojax.motion.skills import GRAB
from aibojax.sim import physics
from aibojax.sim.scene import BALL_QPOS, Scene, build_scene
from aibojax.types import Command

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
QPOS0 = 1  # FULLPHYSICS state layout: time, qpos, qvel, ...


def skill_scene(servo: str = "ers7") -> Scene:
    """The one-robot scene with the given leg servo model (``physics.SERVOS``; the
    calibrated ``ers7`` is the scene's own) and that model's command latency."""
    scene = build_scene(1)
    physics.apply_servo(scene.model, servo, prefix="r0/")
    return dataclasses.replace(scene, latency_frames=physics.resolve_servo(servo).latency_frames)


def body_pose(qpos_robot: np.ndarray) -> np.ndarray:
    """(B, 4, 4) world_from_body from robot qpos (B, >=7) (free joint first)."""
    q = qpos_robot[:, 3:7]
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rot = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], 1)
    pose = np.zeros((q.shape[0], 4, 4))
    pose[:, :3, :3], pose[:, :3, 3], pose[:, 3, 3] = rot, qpos_robot[:, :3], 1.0
    return pose


def initial_states(scene: Scene, qpos: np.ndarray) -> np.ndarray:
    """(B, nstate) FULLPHYSICS states at rest from (B, nq) qpos."""
    m, d = scene.model, mujoco.MjData(scene.model)
    out = np.empty((qpos.shape[0], mujoco.mj_stateSize(m, STATE_SPEC)))
    for b, q in enumerate(qpos):
        d.qpos[:], d.qvel[:], d.ctrl[:] = q, 0.0, scene.stand_ctrl
        mujoco.mj_forward(m, d)
        mujoco.mj_getState(m, d, out[b], STATE_SPEC)
    return out


@functools.cache
def batched_step(controller: MotionController):
    """The controller's step, vmapped over worlds and jitted: one compile per controller."""
    return jax.jit(jax.vmap(controller.step, in_axes=(0, None, 0, 0, None)))


@functools.cache
def batched_hold_step(controller: MotionController):
    """The controller's step with each world's own hold gait (last argument, (B, 14): the
    12 ellipse parameters and the rotation centre (x, y) m; or (B, 26): then also the 12
    of the hold walk), vmapped and jitted."""
    def one(state, command, pose, look, valid, hold):
        walk = hold[14:] if hold.shape[0] > 14 else controller.bank.hold_walk_params
        bank = dataclasses.replace(controller.bank, hold_params=hold[:12],
                                   hold_irc=hold[12:14], hold_walk_params=walk)
        return dataclasses.replace(controller, bank=bank).step(state, command, pose, look, valid)
    return jax.jit(jax.vmap(one, in_axes=(0, None, 0, 0, None, 0)))


def run_controller(scene: Scene, controller: MotionController, state: np.ndarray,
                   command_at: Callable[[int], Command], frames: int,
                   look_target: np.ndarray | None = None,
                   motion: MotionState | None = None, hold: np.ndarray | None = None):
    """Run B worlds of the one-robot scene for ``frames`` 8 ms frames.

    ``command_at(frame)`` gives the (unbatched) command of that frame for every world;
    ``look_target`` (B, 2) world metres or None; ``hold`` (B, 14 or 26) or None: each world's
    hold gait (``batched_hold_step``) in place of the skill bank's. The servos act on each
    frame's targets ``scene.latency_frames`` frames late. Returns qpos per frame
    (B, frames, nq), targets (B, frames, 18) and the final ``MotionState`` (batched).
    """
    m, batch = scene.model, state.shape[0]
    nq = m.nq
    if hold is None:
        step = batched_step(controller)
    else:
        held, hold = batched_hold_step(controller), jnp.asarray(hold, jnp.float32)
        step = lambda *args: held(*args, hold)  # noqa: E731
    if motion is None:
        motion = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), controller.init())
    look = jnp.zeros((batch, 2)) if look_target is None else jnp.asarray(look_target)
    datas = [mujoco.MjData(m) for _ in range(os.cpu_count() or 1)]
    rq = scene.robot_qpos(0)
    qs, ts = [], []
    ctrl = np.tile(scene.stand_ctrl, (batch, scene.substeps, 1))
    pending = [np.tile(scene.stand_ctrl, (batch, 1))] * scene.latency_frames
    for f in range(frames):
        pose = body_pose(state[:, QPOS0 + rq.start : QPOS0 + rq.stop])
        motion, target, _ = step(motion, command_at(f), jnp.asarray(pose, jnp.float32), look,
                                 jnp.bool_(look_target is not None))
        target = np.asarray(target)
        pending.append(target[:, :17])
        ctrl[:, :, :] = pending.pop(0)[:, None]
        states, _ = mj_rollout.rollout(m, datas, state, ctrl, persistent_pool=True)
        state = states[:, -1]
        qs.append(state[:, QPOS0 : QPOS0 + nq].copy())
        ts.append(target)
    return np.stack(qs, 1), np.stack(ts, 1), motion


def place_robot_behind_ball(scene: Scene, rng: np.random.Generator, batch: int,
                            ball_ahead: float, lateral: float = 0.0, jitter: float = 0.01,
                            yaw_jitter_deg: float = 3.0) -> np.ndarray:
    """(B, nq) qpos: the robot at the origin facing +x (yaw jittered), the ball
    ``ball_ahead`` m in front of the body origin and ``lateral`` m to its left, both
    jittered by up to ``jitter`` m."""
    qpos = np.tile(scene.stand_qpos, (batch, 1))
    rq = scene.robot_qpos(0)
    for b in range(batch):
        yaw = math.radians(rng.uniform(-yaw_jitter_deg, yaw_jitter_deg))
        qpos[b, rq.start : rq.start + 2] = 0.0
        qpos[b, rq.start + 3 : rq.start + 7] = math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)
        qpos[b, BALL_QPOS.start : BALL_QPOS.start + 2] = (
            ball_ahead + rng.uniform(-jitter, jitter), lateral + rng.uniform(-jitter, jitter))
    return qpos


FALL_POSES = ("front", "back", "side")
# Body orientation of each fall pose (axis, angle): nose down, upside down, on a side.
_FALL_ROTATIONS = {"front": ((0.0, 1.0, 0.0), math.pi / 2), "back": ((1.0, 0.0, 0.0), math.pi),
                   "side": ((1.0, 0.0, 0.0), math.pi / 2)}
_COLLIDERS = ("torso", "head", "LF_paw", "RF_paw", "LH_paw", "RH_paw")


def _quat(axis, angle: float) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_axisAngle2Quat(q, np.asarray(axis, np.float64), angle)
    return q


def place_fallen(scene: Scene, rng: np.random.Generator, batch: int, pose: str,
                 tilt_deg: float = 10.0, joint_jitter: float = 0.1) -> np.ndarray:
    """(B, nq) qpos of the robot dropped in fall ``pose`` (one of ``FALL_POSES``; "side"
    alternates the right and left side), at a random yaw, the body tilted by up to
    ``tilt_deg`` about its x and y axes, the joints jittered by up to ``joint_jitter`` rad
    around the stand, its lowest collision geom 1 cm above the carpet; the ball far away."""
    if pose not in FALL_POSES:
        raise ValueError(f"pose {pose!r} unknown; use one of {FALL_POSES}")
    m, d = scene.model, mujoco.MjData(scene.model)
    rq = scene.robot_qpos(0)
    geoms = [m.geom(f"r0/{g}").id for g in _COLLIDERS]
    qpos = np.tile(scene.stand_qpos, (batch, 1))
    axis, angle = _FALL_ROTATIONS[pose]
    tilt = math.radians(tilt_deg)
    for b in range(batch):
        side = -1.0 if pose == "side" and b % 2 else 1.0
        q = _quat((0, 0, 1), rng.uniform(-math.pi, math.pi))
        for part in (_quat(axis, side * angle), _quat((1, 0, 0), rng.uniform(-tilt, tilt)),
                     _quat((0, 1, 0), rng.uniform(-tilt, tilt))):
            mujoco.mju_mulQuat(q, q.copy(), part)
        qpos[b, rq.start + 3 : rq.start + 7] = q
        qpos[b, rq.start + 7 : rq.stop] += rng.uniform(-joint_jitter, joint_jitter, 17)
        qpos[b, BALL_QPOS.start : BALL_QPOS.start + 2] = 3.0, 0.0
        d.qpos[:] = qpos[b]
        mujoco.mj_kinematics(m, d)
        lowest = min(d.geom_xpos[g][2] - m.geom_rbound[g] for g in geoms)
        qpos[b, rq.start + 2] += 0.01 - lowest
    return qpos


def upright(qpos_robot: np.ndarray, min_up: float = 0.8, min_height: float = 0.09) -> np.ndarray:
    """(...,) bool: the body's z axis within ~37 degrees of vertical (cosine >= ``min_up``)
    and the torso at least ``min_height`` m high (standing: 0.12-0.13 m), from robot qpos
    (..., >=7)."""
    flat = qpos_robot.reshape(-1, qpos_robot.shape[-1])
    pose = body_pose(flat)
    ok = (pose[:, 2, 2] >= min_up) & (pose[:, 2, 3] >= min_height)
    return ok.reshape(qpos_robot.shape[:-1])


def roll_ball_at_robot(scene: Scene, rng: np.random.Generator, batch: int,
                       aim: tuple[float, float] = (0.08, 0.18), speed: float = 1.5,
                       distance: float = 1.0) -> np.ndarray:
    """(B, nstate) states: the robot standing at the origin facing +x, the ball
    ``distance`` m ahead at a random y in [-0.3, 0.3] m, rolling (spin matching its speed)
    at ``speed`` m/s toward the point (0, y_aim) with |y_aim| uniform in ``aim`` m, to the
    left in even worlds and to the right in odd ones."""
    m = scene.model
    qpos = np.tile(scene.stand_qpos, (batch, 1))
    rq = scene.robot_qpos(0)
    qpos[:, rq.start : rq.start + 2] = 0.0
    y0 = rng.uniform(-0.3, 0.3, batch)
    y_aim = np.where(np.arange(batch) % 2 == 0, 1.0, -1.0) * rng.uniform(*aim, batch)
    qpos[:, BALL_QPOS.start], qpos[:, BALL_QPOS.start + 1] = distance, y0
    heading = np.stack([-np.full(batch, distance), y_aim - y0], 1)
    v = speed * heading / np.linalg.norm(heading, axis=1, keepdims=True)
    radius = m.geom("ball").size[0]
    state = initial_states(scene, qpos)
    qvel = state[:, QPOS0 + m.nq : QPOS0 + m.nq + m.nv]
    qvel[:, 0:2] = v
    qvel[:, 3], qvel[:, 4] = -v[:, 1] / radius, v[:, 0] / radius  # rolling: omega = z x v / r
    return state


def ball_passed(qpos: np.ndarray, line_x: float = -0.25, half_width: float = 0.4) -> np.ndarray:
    """(B,) bool: the ball crossed ``line_x`` (behind the goalie at the origin) within
    ``half_width`` of the goal's centre line at some frame of ``qpos`` (B, F, nq)."""
    x, y = qpos[:, :, BALL_QPOS.start], qpos[:, :, BALL_QPOS.start + 1]
    return ((x < line_x) & (np.abs(y) < half_width)).any(1)


CHIN_IN_HEAD = np.array([0.05, 0.0, -0.034])  # m: the head capsule's underside, head frame


def chin_ball_distance(scene: Scene, qpos: np.ndarray) -> np.ndarray:
    """(B, F) distance (m) from the ball's centre to the robot's chin (``CHIN_IN_HEAD``)
    at each frame of ``qpos`` (B, F, nq)."""
    m, d = scene.model, mujoco.MjData(scene.model)
    head = m.body("r0/head").id
    out = np.empty(qpos.shape[:2])
    for b in range(qpos.shape[0]):
        for f in range(qpos.shape[1]):
            d.qpos[:] = qpos[b, f]
            mujoco.mj_kinematics(m, d)
            chin = d.xpos[head] + d.xmat[head].reshape(3, 3) @ CHIN_IN_HEAD
            out[b, f] = np.linalg.norm(qpos[b, f, BALL_QPOS.start : BALL_QPOS.start + 3] - chin)
    return out


def yaw_of(qpos_robot: np.ndarray) -> np.ndarray:
    """(B, F) unwrapped body yaw (rad) from robot qpos (B, F, >=7)."""
    pose = body_pose(qpos_robot.reshape(-1, qpos_robot.shape[-1]))
    yaw = np.arctan2(pose[:, 1, 0], pose[:, 0, 0]).reshape(qpos_robot.shape[:2])
    return np.unwrap(yaw, axis=1)


HOLD_TURN_SECONDS = 6.5  # the grab, then a half turn holding the ball
CHIN_STRIDE = 4  # frames between chin-distance checks (32 ms)


@dataclasses.dataclass(frozen=True)
class HoldTurn:
    """Outcome per world of a grab and a turn holding the ball: ``turned`` (B,) bool, the
    body turned 180 degrees; ``half_turn`` (B,) the frame it did (``frames`` if never);
    ``turn`` (B,) rad, the largest turn reached; ``chin_max`` (B,) m, the ball's largest
    distance from the chin from the end of the grab until the half turn."""

    turned: np.ndarray
    half_turn: np.ndarray
    turn: np.ndarray
    chin_max: np.ndarray

    def kept(self, reach: float = 0.10) -> np.ndarray:
        """(B,) bool: turned 180 degrees with the ball within ``reach`` m of the chin."""
        return self.turned & (self.chin_max <= reach)


def hold_turn(scene: Scene, controller: MotionController, qpos: np.ndarray,
              hold: np.ndarray | None = None,
              frames: int = round(HOLD_TURN_SECONDS / 0.008)) -> HoldTurn:
    """Command B worlds (qpos (B, nq), the ball ready for the grab) to own the ball and
    turn left at full rate for ``frames`` frames; ``hold`` as in ``run_controller``."""
    command = idle_command(owns_ball=True, turn=1.0)
    qs, _, _ = run_controller(scene, controller, initial_states(scene, qpos),
                              lambda f: command, frames, hold=hold)
    yaw = yaw_of(qs[:, :, scene.robot_qpos(0)])
    gained = yaw - yaw[:, :1]
    turned = gained >= np.pi
    half_turn = np.where(turned.any(1), turned.argmax(1), frames)
    grabbed = int(np.ceil(controller.bank.duration[GRAB] / 0.008))
    dist = chin_ball_distance(scene, qs[:, grabbed::CHIN_STRIDE])
    frame = grabbed + CHIN_STRIDE * np.arange(dist.shape[1])
    chin_max = np.where(frame[None] <= half_turn[:, None], dist, 0.0).max(1)
    return HoldTurn(turned.any(1), half_turn, gained.max(1), chin_max)


HOLD_WALK_SECONDS = 7.5  # the grab, then 7 s walking straight ahead holding the ball


@dataclasses.dataclass(frozen=True)
class HoldWalk:
    """Outcome per world of a grab and a walk straight ahead holding the ball, from the end
    of the grab: ``distance`` (B,) m the body covered along its heading at the grab's end;
    ``kept_distance`` (B,) m of it covered before the ball first left ``reach`` of the
    chin (all of it if never); ``chin_max`` (B,) m, the ball's largest distance from the
    chin; ``seconds`` the walk's duration."""

    distance: np.ndarray
    kept_distance: np.ndarray
    chin_max: np.ndarray
    seconds: float

    def kept(self, distance: float) -> np.ndarray:
        """(B,) bool: walked ``distance`` m with the ball within reach of the chin."""
        return self.kept_distance >= distance


def hold_walk(scene: Scene, controller: MotionController, qpos: np.ndarray,
              hold: np.ndarray | None = None, speed: float = 1.0, reach: float = 0.10,
              frames: int = round(HOLD_WALK_SECONDS / 0.008)) -> HoldWalk:
    """Command B worlds (qpos (B, nq), the ball ready for the grab) to own the ball and
    walk straight ahead at ``speed`` (fraction of the forward limit) for ``frames``
    frames; ``hold`` as in ``run_controller``."""
    command = idle_command(owns_ball=True, speed=speed)
    qs, _, _ = run_controller(scene, controller, initial_states(scene, qpos),
                              lambda f: command, frames, hold=hold)
    grabbed = int(np.ceil(controller.bank.duration[GRAB] / 0.008))
    rq = scene.robot_qpos(0)
    robot = qs[:, grabbed::CHIN_STRIDE, rq]
    heading = yaw_of(robot[:, :1])[:, 0]
    step = robot[:, :, :2] - robot[:, :1, :2]
    ahead = step[..., 0] * np.cos(heading)[:, None] + step[..., 1] * np.sin(heading)[:, None]
    dist = chin_ball_distance(scene, qs[:, grabbed::CHIN_STRIDE])
    lost = dist > reach
    first = np.where(lost.any(1), lost.argmax(1), dist.shape[1])
    before = np.arange(dist.shape[1])[None] < first[:, None]
    kept = np.where(before, ahead, -np.inf).max(1, initial=0.0)
    return HoldWalk(ahead[:, -1], np.maximum(kept, 0.0), dist.max(1),
                    (frames - grabbed) * 0.008)
