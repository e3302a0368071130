"""Closed-loop robots in MJX physics: every stage real, batched over worlds.

One ``step`` is one camera frame (``MOTION_FRAMES`` x 8 ms = 32 ms, the ERS-7 camera's
30 Hz to within 7%). For each robot of the scene, in order:

1. the synthetic camera draws the scene as the physics state has it, from the head
   camera that MJX computes (``aibojax.sim.robot_sensors.camera_scene``), with the
   camera's distortion, noise and lighting;
2. the robot senses what an ERS-7 senses (image, joint angles, gravity, the chin
   sensor, odometry with multiplicative noise, its inbox) and runs its tick
   (``aibojax.agent``): vision, observations, localization, belief, decision;
3. the motion controller turns the command into joint targets every 8 ms frame, and
   physics runs ``scene.substeps`` steps per frame; the servos act on each frame's
   targets one frame late (the scene's ``latency_frames``, the ERS-7 servo model's).

Nothing in the robot's tick sees the true pose: it enters only through the rendered
image. ``LoopWorld`` is static (close over it); ``LoopState`` is the pytree that
``jax.lax.scan`` carries and ``jax.vmap`` batches over worlds.
"""

from __future__ import annotations

import dataclasses
import functools
import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from mujoco import mjx
from mujoco import rollout as mj_rollout

from aibojax.agent import Agent, AgentState, Sensors
from aibojax.agent.sensors import (
    LEG_ODOMETRY_SIGMA_THETA,
    LEG_ODOMETRY_SIGMA_XY,
    body_height,
    calibrated_leg_odometry,
    lagged_motion,
    leg_odometry,
    level_from_body,
)
from aibojax.comm.message import Inbox, empty_message
from aibojax.localization import LocalizationParams
from aibojax.motion.controller import SKILL, MotionController, MotionState, idle_command
from aibojax.robot import constants as C
from aibojax.sim.robot_sensors import (
    RobotIndex,
    camera_scene,
    chin_pressed,
    planar_pose,
    proprioception,
)
from aibojax.sim.scene import ROBOT_NU, Scene
from aibojax.sim.skill_eval import CHIN_IN_HEAD
from aibojax.types import Command, GameInfo
from aibojax.vision import render

MOTION_FRAMES = 4  # 8 ms motion frames per camera frame
# The chin sensor feels a ball whose centre lies this near the chin: a held ball stays
# within 8 cm of it while the robot walks (C MuJoCo, holding walk at half speed); a ball
# 13 cm ahead of the shoulders, ready for the grab, lies 14 cm from it.
CHIN_REACH = 0.10  # m
# Holding the ball, the walk covers this fraction of the commanded distance (C MuJoCo,
# the learned walk at half speed with the ball under the chin: 0.12 of 0.27 m/s).
HOLD_STRIDE = 0.45
ODOMETRY = ("commanded", "legs", "legs_raw", "achieved")


def localization_params(odometry: str = "legs") -> LocalizationParams:
    """A robot's localization parameters for the loop's ``odometry`` (``ODOMETRY``): on
    the calibrated leg odometry ("legs") the movement update's noise is what is left of
    that odometry's error against the true motion (``aibojax.agent.sensors.
    LEG_ODOMETRY_SIGMA_XY``, ``_THETA``; Impossibles 2007 report, section 5.2: the
    movement's probability density), else the defaults."""
    if odometry not in ODOMETRY:
        raise ValueError(f"odometry {odometry!r}: must be one of {list(ODOMETRY)}")
    params = LocalizationParams()
    if odometry != "legs":
        return params
    return params.replace(odo_sigma_xy_abs=LEG_ODOMETRY_SIGMA_XY,
                          odo_sigma_theta_abs=LEG_ODOMETRY_SIGMA_THETA)


@dataclasses.dataclass(frozen=True, eq=False)
class LoopWorld:
    """Static data of a closed-loop world: the scene, its robots' addresses and teams,
    the robot tick and the motion controller, the camera's colour response, and the
    odometry model.

    odometry: "legs" (default), the robot's own leg odometry: each 8 ms motion frame, the
    body's motion against its lower diagonal pair of paws, from the measured joint
    angles and gravity (``aibojax.agent.sensors.leg_odometry``), each camera frame's
    increment lagged and scaled for how the body follows its slipping paws
    (``aibojax.agent.sensors.lagged_motion``, ``calibrated_leg_odometry``); "legs_raw",
    the same without that calibration (what it is fit on); "commanded", the walk
    velocity the motion controller commanded times the frame (the
    movement data from the motion controller, Impossibles 2007 report, section 5.4): in
    this physics the walk falls far short of commands that change from frame to frame,
    so it overstates forward motion about fivefold and misses most turns; or
    "achieved", the torso's true displacement over the last frame in the robot frame at
    its start: a baseline for what a perfectly calibrated odometry would give, never a
    sensor.
    odometry_noise: multiplicative noise on each increment, 1 sigma, independent per
    frame and component."""

    scene: Scene
    mjx_model: mjx.Model
    robots: tuple[RobotIndex, ...]
    teams: np.ndarray
    ball_body: int
    agent: Agent
    motion: MotionController
    render_params: render.RenderParams
    odometry_noise: float = 0.1
    odometry: str = "legs"

    @classmethod
    def create(cls, scene: Scene, agent: Agent, motion: MotionController,
               render_params: render.RenderParams | None = None,
               odometry_noise: float = 0.1, odometry: str = "legs") -> LoopWorld:
        if odometry not in ODOMETRY:
            raise ValueError(f"odometry {odometry!r}: must be one of {list(ODOMETRY)}")
        if scene.latency_frames > 1:
            raise ValueError(f"scene.latency_frames is {scene.latency_frames}; the loop delays "
                             "commands by at most one frame (the motion state keeps one)")
        n = scene.num_robots
        robots = tuple(RobotIndex.find(scene.model, f"r{i}/") for i in range(n))
        teams = np.array([0 if i < -(-n // 2) else 1 for i in range(n)], np.int32)
        return cls(scene, mjx.put_model(scene.model), robots, teams,
                   int(scene.model.body("ball").id), agent, motion,
                   render_params or render.default_render_params(), odometry_noise, odometry)

    @property
    def num_robots(self) -> int:
        return len(self.robots)


@struct.dataclass
class Kinematics:
    """The parts of a physics state that sensing reads (``mjx.Data`` has them too):
    qpos (nq,), xpos (nbody, 3), xmat (nbody, 9), cam_xpos (ncam, 3), cam_xmat (ncam, 9)."""

    qpos: jax.Array
    xpos: jax.Array
    xmat: jax.Array
    cam_xpos: jax.Array
    cam_xmat: jax.Array


@struct.dataclass
class LoopState:
    """data: the MJX state (or, on the C MuJoCo path, the ``Kinematics`` of the host
    state); agents, motion: per-robot states with leading axis (R,); command: the robots'
    last ``Command`` (R,); velocity: (R, 3) walk velocity the controller last commanded
    (vx, vy m/s, omega rad/s); moved: (R, 3) each torso's displacement over the last
    camera frame (dx, dy m in the robot frame at its start, dtheta rad), the true one
    (odometry "achieved", "commanded") or as the legs measured it ("legs", "legs_raw");
    odometry_lag: (R, 3) the leg odometry calibration's lagged motion after the last
    camera frame (``calibrated_leg_odometry``); time: () s; key."""

    data: mjx.Data | Kinematics
    agents: AgentState
    motion: MotionState
    command: Command
    velocity: jax.Array
    moved: jax.Array
    odometry_lag: jax.Array
    time: jax.Array
    key: jax.Array


def init_state(world: LoopWorld, key: jax.Array, qpos: jax.Array, strategies,
               known_pose: jax.Array | None = None) -> LoopState:
    """A world at ``qpos`` (nq,) (``Scene.place``), every robot standing and knowing
    nothing (or starting its localization at ``known_pose`` (R, 3)). ``strategies``: the
    players' params with leading axis (R,)."""
    data = mjx.make_data(world.mjx_model).replace(
        qpos=jnp.asarray(qpos, jnp.float32), ctrl=jnp.asarray(world.scene.stand_ctrl))
    data = mjx.forward(world.mjx_model, data)
    return init_robots(world, key, data, strategies, known_pose)


def init_robots(world: LoopWorld, key: jax.Array, data, strategies,
                known_pose: jax.Array | None = None) -> LoopState:
    """The robots' side of ``init_state`` around a given physics state (``mjx.Data`` or
    ``Kinematics``)."""
    n = world.num_robots
    k_agents, k_run = jax.random.split(key)
    keys = jax.random.split(k_agents, n)
    if known_pose is None:
        agents = jax.vmap(lambda k, s, t: world.agent.init(k, s, t))(
            keys, strategies, jnp.asarray(world.teams))
    else:
        agents = jax.vmap(lambda k, s, t, p: world.agent.init(k, s, t, p))(
            keys, strategies, jnp.asarray(world.teams), known_pose)
    motion = jax.vmap(lambda _: world.motion.init())(jnp.arange(n))
    command = jax.vmap(lambda _: idle_command())(jnp.arange(n))
    return LoopState(data=data, agents=agents, motion=motion, command=command,
                     velocity=jnp.zeros((n, 3)), moved=jnp.zeros((n, 3)),
                     odometry_lag=jnp.zeros((n, 3)), time=jnp.zeros(()),
                     key=k_run)


def empty_inbox() -> Inbox:
    """An inbox with nothing received (robots without teammates, or radios off)."""
    msgs = jax.tree.map(lambda x: jnp.stack([x] * 3), empty_message())
    return Inbox(messages=msgs, received=jnp.zeros(3, bool), mate_dead=jnp.zeros(3, bool))


def robot_from_body(gravity: jax.Array, height: jax.Array) -> jax.Array:
    """(4, 4) the body in the robot frame: levelled by gravity, at ``height`` m."""
    return jnp.eye(4).at[:3, :3].set(level_from_body(gravity).T).at[2, 3].set(height)


def _sense(world: LoopWorld, state: LoopState, key: jax.Array, inbox: Inbox):
    """Every robot's Sensors of this frame (leading axis R) and the rendered frames."""
    d = state.data
    n = world.num_robots
    k_img, k_odo = jax.random.split(key)
    ball = d.xpos[world.ball_body]
    scenes = [camera_scene(d.xpos, d.xmat, d.cam_xpos, d.cam_xmat, world.robots,
                           world.teams, i, ball) for i in range(n)]
    scenes = jax.tree.map(lambda *x: jnp.stack(x), *scenes)
    frames = jax.vmap(render.render, in_axes=(0, None, 0))(
        scenes, world.render_params, jax.random.split(k_img, n))
    legs, heads, gravity = zip(*(proprioception(d.qpos, d.xmat, r) for r in world.robots),
                               strict=True)
    if world.odometry == "legs":
        increment = calibrated_leg_odometry(state.odometry_lag)
    elif world.odometry in ("achieved", "legs_raw"):
        increment = state.moved
    else:
        # The robot's odometry knows its holding walk's calibration, as it knows its walk's.
        scale = jnp.where(state.motion.holding[:, None],
                          jnp.array([HOLD_STRIDE, HOLD_STRIDE, 1.0]), 1.0)
        increment = state.velocity * (MOTION_FRAMES * C.CONTROL_DT) * scale
    odometry = increment * (1.0 + world.odometry_noise * jax.random.normal(k_odo, (n, 3)))
    inboxes = jax.tree.map(lambda x: jnp.stack([x] * n), inbox)
    chin = jnp.stack([chin_pressed(d.xpos, d.xmat, r, ball, CHIN_IN_HEAD, CHIN_REACH)
                      for r in world.robots])
    return Sensors(image=frames.image, leg_joints=jnp.stack(legs), head_joints=jnp.stack(heads),
                   gravity=jnp.stack(gravity), odometry=odometry, inbox=inboxes, chin=chin,
                   oracle_pose=true_poses(world, state)), frames


@struct.dataclass
class StepInfo:
    """What one frame showed, for scoring: ball_visible (R,) float32, the fraction of the
    ball's disc visible in each robot's true image; odometry (R, 3), what each robot's
    odometry read (``Sensors.odometry``)."""

    ball_visible: jax.Array
    odometry: jax.Array


def step(world: LoopWorld, state: LoopState, game: GameInfo,
         inbox: Inbox | None = None) -> tuple[LoopState, StepInfo]:
    """One camera frame of every robot (see the module docstring). ``game``: GameInfo
    with leading axis (R,); ``inbox``: the same for every robot (default: empty)."""
    state, info = robots_tick(world, state, game, inbox)
    return advance(world, state), info


def advance(world: LoopWorld, state: LoopState) -> LoopState:
    """One camera frame of the motion controller and MJX physics on the robots' last
    commands (the part of ``step`` after the tick). The motion frames are a ``lax.scan``
    (one copy of the physics step in the program, not ``MOTION_FRAMES``)."""
    def motion_frame(carry, _):
        data, motion, velocity, legs = carry
        motion, ctrl, velocity = motion_targets(world, data, motion, state.command,
                                                state.agents.look, state.agents.look_valid)
        after = jax.lax.fori_loop(0, world.scene.substeps,
                                  lambda _, d: mjx.step(world.mjx_model, d),
                                  data.replace(ctrl=ctrl))
        after = refresh_kinematics(world, after)
        return (after, motion, velocity, legs_moved(world, legs, data, after, motion)), None

    carry = (state.data, state.motion, state.velocity, jnp.zeros((world.num_robots, 3)))
    (data, motion, velocity, legs), _ = jax.lax.scan(motion_frame, carry, None,
                                                     length=MOTION_FRAMES)
    moved = legs if world.odometry in ("legs", "legs_raw") else relative_motion(
        data_poses(world, state.data), data_poses(world, data))
    return with_moved(state.replace(data=data, motion=motion, velocity=velocity), moved)


def with_moved(state: LoopState, moved: jax.Array) -> LoopState:
    """``state`` after a camera frame in which the robots' torsos moved by ``moved``
    (R, 3), with the leg odometry calibration's lagged motion moved on by it."""
    lag = lagged_motion(state.odometry_lag, moved, MOTION_FRAMES * C.CONTROL_DT)
    return state.replace(moved=moved, odometry_lag=lag)


def refresh_kinematics(world: LoopWorld, data: mjx.Data) -> mjx.Data:
    """``data`` with body and camera poses computed for its ``qpos`` (``mjx.step`` leaves
    those of the state before its integration), as the C MuJoCo path's ``kinematics``
    gives them to the sensors and the controller."""
    return mjx.camlight(world.mjx_model, mjx.kinematics(world.mjx_model, data))


def leg_increments(world: LoopWorld, before, after) -> jax.Array:
    """(R, 3) every robot's leg odometry (``leg_odometry``) between two physics states one
    motion frame apart (``mjx.Data`` or ``Kinematics``)."""
    def one(r):
        legs0, _, g0 = proprioception(before.qpos, before.xmat, r)
        legs1, _, g1 = proprioception(after.qpos, after.xmat, r)
        return leg_odometry(legs0, g0, legs1, g1)

    return jnp.stack([one(r) for r in world.robots])


def legs_moved(world: LoopWorld, total: jax.Array, before, after,
               motion: MotionState) -> jax.Array:
    """(R, 3) ``total`` followed by every robot's leg odometry over one motion frame
    (``leg_increments``), none for a robot whose controller plays a skill (a kick, the
    grab, a get-up) in it: the robot's own motion module knows it plays one, and the
    legs' stance model, made for the walk, reads a kick as a turn (C MuJoCo closed loop,
    70 striker kicks: over the 1.3 s from a kick's start the leg odometry turned a
    median 52 degrees, the torso 8)."""
    step = leg_increments(world, before, after)
    return compose_motion(total, jnp.where((motion.mode == SKILL)[:, None], 0.0, step))


def compose_motion(total: jax.Array, step: jax.Array) -> jax.Array:
    """(..., 3) the planar motion ``total`` followed by ``step`` (each (dx, dy, dtheta) in
    the frame where it starts)."""
    c, s = jnp.cos(total[..., 2]), jnp.sin(total[..., 2])
    return jnp.stack([total[..., 0] + c * step[..., 0] - s * step[..., 1],
                      total[..., 1] + s * step[..., 0] + c * step[..., 1],
                      total[..., 2] + step[..., 2]], -1)


def robots_tick(world: LoopWorld, state: LoopState, game: GameInfo,
                inbox: Inbox | None = None) -> tuple[LoopState, StepInfo]:
    """Every robot senses the physics state and runs its tick (no physics step): the
    new agents and commands, and the time advanced by one camera frame."""
    k_next, k_sense = jax.random.split(state.key)
    sensors, frames = _sense(world, state, k_sense, inbox or empty_inbox())
    agents, command = jax.vmap(world.agent.step)(state.agents, sensors, game)
    state = state.replace(agents=agents, command=command, key=k_next,
                          time=state.time + MOTION_FRAMES * C.CONTROL_DT)
    return state, StepInfo(ball_visible=frames.truth.ball_visible, odometry=sensors.odometry)


def motion_targets(world: LoopWorld, kin, motion: MotionState, command: Command,
                   look: jax.Array | None = None, look_valid: jax.Array | None = None):
    """One 8 ms frame of every robot's controller: (motion states, ctrl (R * 17,),
    commanded velocities (R, 3)). ``kin``: ``Kinematics`` or ``mjx.Data``; look (R, 2) m:
    each robot's look target in its robot frame (``AgentState.look``), used where
    look_valid (R,) (default: none). ``ctrl`` is what the servos act on this frame: with
    the scene's one frame of latency the targets of the frame before (the motion state
    keeps them)."""
    n = world.num_robots
    # The controller knows the body as the robot senses it: its orientation from the
    # accelerometer (no yaw) and its height from the legs, in the robot frame.
    legs, _, gravity = (jnp.stack(x) for x in zip(
        *(proprioception(kin.qpos, kin.xmat, r) for r in world.robots), strict=True))
    body = jax.vmap(robot_from_body)(gravity, jax.vmap(body_height)(legs, gravity))
    look = jnp.zeros((n, 2)) if look is None else look
    look_valid = jnp.zeros(n, bool) if look_valid is None else look_valid
    new, targets, info = jax.vmap(world.motion.step)(motion, command, body, look, look_valid)
    acting = motion.targets if world.scene.latency_frames else targets
    return new, acting[:, :ROBOT_NU].reshape(-1), info.velocity


def true_poses(world: LoopWorld, state: LoopState) -> jax.Array:
    """(R, 3) every robot's true (x, y, yaw), for scoring only (never given to a robot)."""
    return data_poses(world, state.data)


def data_poses(world: LoopWorld, data) -> jax.Array:
    """(R, 3) every robot's true (x, y, yaw) in a physics state (``mjx.Data`` or
    ``Kinematics``)."""
    return jnp.stack([planar_pose(data.xpos, data.xmat, r.torso) for r in world.robots])


def relative_motion(before: jax.Array, after: jax.Array) -> jax.Array:
    """(..., 3) the motion from planar poses ``before`` to ``after`` (..., 3): (dx, dy) in
    the frame of ``before``, metres, and the heading change wrapped to [-pi, pi)."""
    d = after[..., :2] - before[..., :2]
    c, s = jnp.cos(before[..., 2]), jnp.sin(before[..., 2])
    turn = jnp.mod(after[..., 2] - before[..., 2] + jnp.pi, 2 * jnp.pi) - jnp.pi
    return jnp.stack([c * d[..., 0] + s * d[..., 1], c * d[..., 1] - s * d[..., 0], turn], -1)


def ball_position(world: LoopWorld, state: LoopState) -> jax.Array:
    """(3,) the ball's centre, metres."""
    return state.data.xpos[world.ball_body]


class MujocoPhysics:
    """The C MuJoCo path of the loop (CPU): the robots' tick and controller run jitted and
    vmapped over worlds; physics steps all worlds on CPU threads (``mujoco.rollout``).

    ``start(qpos (W, nq), qvel (W, nv))`` returns the host physics state; ``frame``
    advances every world by one camera frame exactly as ``step`` does on MJX.
    """

    def __init__(self, world: LoopWorld):
        self.world = world
        self.model = world.scene.model
        self.datas = [mujoco.MjData(self.model) for _ in range(os.cpu_count() or 1)]
        self.scratch = mujoco.MjData(self.model)
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._motion = jax.jit(jax.vmap(functools.partial(motion_targets, world)))
        self._moved = jax.jit(jax.vmap(lambda a, b: relative_motion(
            data_poses(world, a), data_poses(world, b))))
        self._legs = jax.jit(jax.vmap(functools.partial(legs_moved, world)))

    def start(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        m, d = self.model, self.scratch
        out = np.empty((len(qpos), mujoco.mj_stateSize(m, self.spec)))
        for b in range(len(qpos)):
            d.qpos[:], d.qvel[:], d.ctrl[:] = qpos[b], qvel[b], self.world.scene.stand_ctrl
            mujoco.mj_forward(m, d)
            mujoco.mj_getState(m, d, out[b], self.spec)
        return out

    def kinematics(self, phys: np.ndarray) -> Kinematics:
        """(W, ...) ``Kinematics`` of host states (W, nstate)."""
        m, d = self.model, self.scratch
        rows = []
        for state in phys:
            mujoco.mj_setState(m, d, state, self.spec)
            mujoco.mj_kinematics(m, d)
            mujoco.mj_camlight(m, d)
            rows.append((d.qpos.copy(), d.xpos.copy(), d.xmat.copy(), d.cam_xpos.copy(),
                         d.cam_xmat.copy()))
        cols = zip(*rows, strict=True)
        return Kinematics(*(jnp.asarray(np.stack(c), jnp.float32) for c in cols))

    def frame(self, phys: np.ndarray, state: LoopState, tick) -> tuple:
        """One camera frame of W worlds. ``tick(state) -> (state, info)`` is the jitted,
        vmapped ``robots_tick`` with the scenario's game. Returns (phys, state, info)."""
        state, info = tick(state.replace(data=self.kinematics(phys)))
        motion, velocity, kin = state.motion, state.velocity, state.data
        start, legs = kin, jnp.zeros((len(phys), self.world.num_robots, 3))
        for _ in range(MOTION_FRAMES):
            motion, ctrl, velocity = self._motion(kin, motion, state.command,
                                                  state.agents.look, state.agents.look_valid)
            ctrl = np.repeat(np.asarray(ctrl, np.float64)[:, None], self.world.scene.substeps, 1)
            states, _ = mj_rollout.rollout(self.model, self.datas, phys, ctrl,
                                           persistent_pool=True)
            phys = states[:, -1]
            before, kin = kin, self.kinematics(phys)
            if self.world.odometry in ("legs", "legs_raw"):
                legs = self._legs(legs, before, kin, motion)
        moved = legs if self.world.odometry in ("legs", "legs_raw") else self._moved(start, kin)
        return phys, with_moved(state.replace(data=kin, motion=motion, velocity=velocity),
                                moved), info
