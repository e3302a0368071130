"""Closed-loop scenarios: one ERS-7 in physics perceiving, localizing, deciding and
moving by itself, batched over worlds.

* ``striker``: robot and ball placed at random; success is a goal in the sky-blue (+x)
  goal within the time limit.
* ``localize``: walk the legged league's five-point path on the robot's own localization
  (``aibojax.localization.scenario.FIVE_POINTS``); scored by the localization error.
* ``kidnap``: ``localize``, with the robot teleported at ``kidnap_at``; scored by the time
  until the belief is back within ``recovered_within`` of the truth.
* ``goalie``: the robot guards the yellow (-x) goal; balls are shot at the goal from
  random positions; success is no goal within the time limit.

Placements are drawn on the host from ``seed`` and the world's index, so a world's
start does not depend on the batch it runs in. Every run returns a ``Trace`` of one
record per camera frame; ``summarize`` turns it into rates with Wilson intervals, times
and localization errors.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import field

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from tqdm import tqdm

from aibojax import distributed
from aibojax import field as fieldlib
from aibojax.agent import AgentConfig, make_agent
from aibojax.belief import model as wmlib
from aibojax.config import ConfigError, checked, non_negative, one_of, positive
from aibojax.io.common import (
    TableError,
    check_header,
    pop_json_header,
    read_npz,
    write_npz_with_header,
)
from aibojax.localization import LocalizationParams, make_localizer
from aibojax.localization.observation import empty_percepts
from aibojax.localization.scenario import FIVE_POINTS, recovery_steps, run_localizer
from aibojax.localization.scenario import Run as LocRun
from aibojax.match import referee
from aibojax.motion.controller import learned_controller
from aibojax.sim import closed_loop as loop
from aibojax.sim.scene import BALL_QPOS, BALL_QVEL, build_scene
from aibojax.stats import wilson_interval
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.strategy.waypoints import make_waypoint_player
from aibojax.types import GameInfo, LandmarkObservations
from aibojax.vision.default_tables import load_default_tables

SCENARIOS = ("striker", "localize", "kidnap", "goalie")
# The carpet's outer wall (the field's 300 mm white wall around the carpet, 2004 rules):
# the scene's robots do not collide with walls (in a match the referee keeps them on the
# field), so a scenario stops the robot's torso this far inside it, about half the
# ERS-7's 240 mm body and its head.
WALL_CLEARANCE = 0.15  # m
LOCALIZATION = ("plpdl", "mcl_srl", "mcl", "markov", "oracle")


@checked
@dataclasses.dataclass(frozen=True)
class ScenarioConfig:
    """One scenario run.

    name: one of ``SCENARIOS``. worlds: worlds run at once. seconds: s of play per world.
    localization: one of ``LOCALIZATION`` ("oracle" is the true pose, a baseline);
    localization_size: break points (plpdl), particles (mcl) or cm (markov).
    seed: placements and noise. kidnap_at: s (kidnap only). recovered_within: m.
    shot_speed: (low, high) m/s of the goalie's shots. physics: "mjx" (jitted whole,
    for accelerators), "mujoco" (C MuJoCo on CPU threads, the fast CPU path) or "auto"
    (mjx on an accelerator, else mujoco). start (striker): "random" places robot and
    ball anywhere; "behind_ball" puts the robot 1 m behind the ball, facing the goal,
    the ball at x uniform in ``ball_x`` (m; |y| < 0.5 m).
    known_start: localization starts at the true start pose (as a robot placed for a
    kick-off knows where it stands); else from global uncertainty. lost_spread: m, the
    estimate's spread beyond which the robot stops to look for landmarks. odometry: the
    loop's odometry model (``closed_loop.LoopWorld``): "legs" (default; the robot's leg
    odometry from its joint angles, calibrated), "legs_raw" (uncalibrated), "achieved"
    (the walk's true displacement with noise: a baseline, not a sensor) or "commanded"
    (the commanded walk, which this physics does not follow closely). recovered_hold: s
    the kidnapped belief must stay within ``recovered_within`` to count as recovered.
    play (striker, goalie): "kick" (default), the robot going for the ball walks behind
    it and kicks it at the goal from a standing approach (``behaviors.approach_kick``);
    "dribble", it takes the ball under the chin and walks it in (the next three fields).
    shoot_range: m, a robot holding the ball kicks within this distance
    of the goal; 0 (the default) never kicks and dribbles into the goal (a kick played
    from the chin rolls the ball under 0.2 m in physics, with either servo model).
    dribble_speed: walk speed fraction while holding the ball (at 0.7 and more the
    robot walks over the held ball); dribble_turn: turn fraction per radian of the goal's
    bearing while holding it (sharp turns lose the ball under the body).
    ball_out (striker): a ball out of the field (over a side line, or over the goal line
    beside the goal) is put back at rest as the match referee does
    (``aibojax.match.referee``): 1 m from where it left, toward the striker's own goal.
    batch (C MuJoCo path): worlds run at once (0: all); stop_scored (striker, C MuJoCo
    path): a batch stops once every world in it has scored, and its trace repeats each
    world's last frame from then on (the scoring times stand; the CPU is saved).
    """

    name: str = field(default="striker", metadata=one_of(*SCENARIOS))
    worlds: int = field(default=32, metadata=positive())
    seconds: float = field(default=20.0, metadata=positive())
    localization: str = field(default="plpdl", metadata=one_of(*LOCALIZATION))
    localization_size: int = field(default=32, metadata=positive())
    seed: int = 0
    kidnap_at: float = field(default=15.0, metadata=non_negative())
    recovered_within: float = field(default=0.3, metadata=positive())
    shot_speed: tuple[float, float] = (1.2, 2.0)
    physics: str = field(default="auto", metadata=one_of("auto", "mjx", "mujoco"))
    start: str = field(default="random", metadata=one_of("random", "behind_ball"))
    ball_x: tuple[float, float] = (0.3, 1.3)
    known_start: bool = False
    lost_spread: float = field(default=1.0, metadata=positive())
    odometry: str = field(default="legs", metadata=one_of(*loop.ODOMETRY))
    recovered_hold: float = field(default=1.0, metadata=non_negative())
    play: str = field(default="kick", metadata=one_of(*pl.PLAYS))
    shoot_range: float = field(default=0.0, metadata=non_negative())
    dribble_speed: float = field(default=0.5, metadata=positive())
    dribble_turn: float = field(default=0.3, metadata=positive())
    ball_out: bool = True
    batch: int = field(default=0, metadata=non_negative())
    stop_scored: bool = False

    def __post_init__(self):
        lo, hi = self.shot_speed
        if not 0 < lo <= hi:
            raise ConfigError("needs 0 < low <= high", "shot_speed", self.shot_speed)
        lo, hi = self.ball_x
        half = fieldlib.DEFAULT_FIELD.length / 2
        if not -half < lo <= hi < half:
            raise ConfigError(f"needs {-half} < low <= high < {half} (inside the field)",
                              "ball_x", self.ball_x)

    @property
    def resolved_physics(self) -> str:
        if self.physics != "auto":
            return self.physics
        return "mujoco" if jax.default_backend() == "cpu" else "mjx"

    @property
    def frames(self) -> int:
        return int(math.ceil(self.seconds / frame_period()))


@struct.dataclass
class Trace:
    """One record per camera frame (leading axis T; under vmap (W, T)).

    pose: (3,) true robot pose; estimate: (3,) its own estimate; ball: (3,) ball centre;
    lost: () bool; sensing: () bool, localization asked for more sensing; ball_seen: ()
    bool, vision found the ball; ball_visible: () float32 visible fraction of the ball in
    the true image; holding: () bool, the motion controller holds the ball under the
    chin; goal: () int32 +1 a goal at +x, -1 at -x, 0 none (this frame); out: () bool the
    ball is out of the field (put back after this frame where the config says so);
    kick: () int32
    the kick the robot commanded this frame (``NO_KICK`` none); ball_belief: (2,) m, the
    ball where the robot's belief holds it, robot frame; odometry: (3,)
    what the robot's odometry read; seen: the
    ``LandmarkObservations`` its vision gave localization (with ``odometry``, the inputs
    to replay its localization: ``replay_localization``).
    """

    pose: jax.Array
    estimate: jax.Array
    ball: jax.Array
    lost: jax.Array
    sensing: jax.Array
    ball_seen: jax.Array
    ball_visible: jax.Array
    holding: jax.Array
    goal: jax.Array
    out: jax.Array
    kick: jax.Array
    ball_belief: jax.Array
    odometry: jax.Array
    seen: LandmarkObservations


def _player(cfg: ScenarioConfig):
    if cfg.name in ("localize", "kidnap"):
        return make_waypoint_player(FIVE_POINTS), jnp.zeros(())
    strategy = pl.named_strategy("fuzzy_tsd").replace(
        shoot_range=jnp.float32(cfg.shoot_range), dribble_speed=jnp.float32(cfg.dribble_speed),
        dribble_turn=jnp.float32(cfg.dribble_turn), approach_kick=jnp.bool_(cfg.play == "kick"))
    return pl.make_default_player(tsdlib.build_tsd()), strategy


def localization_params(cfg: ScenarioConfig) -> LocalizationParams:
    """The robot's localization parameters for the scenario's odometry
    (``aibojax.sim.closed_loop.localization_params``)."""
    return loop.localization_params(cfg.odometry)


def make_world(cfg: ScenarioConfig) -> loop.LoopWorld:
    """The one-robot closed-loop world of a scenario."""
    player, _ = _player(cfg)
    plays_ball = cfg.name not in ("localize", "kidnap")
    # The waypoint walk of the localization scenarios has no reason to look for the ball.
    config = AgentConfig(localization=cfg.localization, localization_size=cfg.localization_size,
                         lost_spread=cfg.lost_spread, lost_plays_ball=plays_ball,
                         search_near_after=AgentConfig.search_near_after if plays_ball else 0.0)
    agent = make_agent(player, load_default_tables(), config,
                       loc_params=localization_params(cfg))
    return loop.LoopWorld.create(build_scene(1), agent, learned_controller(),
                                 odometry=cfg.odometry)


def placements(cfg: ScenarioConfig, field: fieldlib.Field = fieldlib.DEFAULT_FIELD):
    """Host-side starts: robot poses (W, 3), ball (W, 2), ball velocities (W, 2) and
    kidnap destinations (W, 3), world w drawn from ``(seed, w)``."""
    hl, hw = field.length / 2, field.width / 2
    robots, balls, vels, kidnaps = [], [], [], []
    for w in range(cfg.worlds):
        rng = np.random.default_rng([cfg.seed, w])
        vel = np.zeros(2)
        if cfg.name == "striker" and cfg.start == "behind_ball":
            ball = rng.uniform([cfg.ball_x[0], -0.5], [cfg.ball_x[1], 0.5])
            to_goal = np.array([hl, 0.0]) - ball
            heading = math.atan2(to_goal[1], to_goal[0])
            robot = np.r_[ball - to_goal / np.linalg.norm(to_goal), heading]
        elif cfg.name == "striker":
            ball = rng.uniform([-1.0, -0.8 * hw], [1.5, 0.8 * hw])
            ang = rng.uniform(-np.pi, np.pi)
            robot = np.r_[ball + 0.8 * np.array([np.cos(ang), np.sin(ang)]),
                          rng.uniform(-np.pi, np.pi)]
            robot[:2] = np.clip(robot[:2], [-hl + 0.3, -hw + 0.3], [hl - 0.3, hw - 0.3])
        elif cfg.name == "goalie":
            robot = np.array([-hl + 0.25, 0.0, 0.0])
            ball = rng.uniform([-1.2, -0.8 * hw], [-0.4, 0.8 * hw])
            aim = np.array([-hl, rng.uniform(-0.3, 0.3) * field.goal_width])
            d = (aim - ball) / np.linalg.norm(aim - ball)
            vel = d * rng.uniform(*cfg.shot_speed)
        else:
            start = np.asarray(FIVE_POINTS[-1])
            robot = np.r_[start + rng.normal(0, 0.1, 2), rng.uniform(-np.pi, np.pi)]
            ball = np.array([0.0, hw + 0.2])  # out of the way: on the carpet border
        kidnap = np.r_[rng.uniform([-hl + 0.5, -hw + 0.5], [hl - 0.5, hw - 0.5]),
                       rng.uniform(-np.pi, np.pi)]
        robots.append(robot)
        balls.append(ball)
        vels.append(vel)
        kidnaps.append(kidnap)
    return np.array(robots), np.array(balls), np.array(vels), np.array(kidnaps)


def _teleport(world: loop.LoopWorld, data, pose):
    """The robot's free joint moved to ``pose`` (x, y, yaw), at rest."""
    q = world.scene.robot_qpos(0)
    v = world.scene.robot_qvel(0)
    quat = jnp.stack([jnp.cos(pose[2] / 2), 0.0, 0.0, jnp.sin(pose[2] / 2)])
    qpos = data.qpos.at[q.start:q.start + 2].set(pose[:2]).at[q.start + 3:q.start + 7].set(quat)
    return data.replace(qpos=qpos, qvel=data.qvel.at[v.start:v.start + 6].set(0.0))


def _at_walls(xy, vxy):
    """The torso's position ``xy`` (..., 2) m and velocity ``vxy`` (..., 2) m/s (world
    frame) as the carpet's outer wall leaves them: a torso that would pass it stays
    ``WALL_CLEARANCE`` inside, its velocity into the wall stopped. NumPy arrays (the C
    MuJoCo path's float64 state) and JAX arrays alike."""
    f = fieldlib.DEFAULT_FIELD
    lim = np.array([f.carpet_length / 2, f.carpet_width / 2]) - WALL_CLEARANCE
    stopped = xy.clip(-lim, lim)
    return stopped, vxy * (stopped == xy)


def _stop_at_walls(world: loop.LoopWorld, data):
    """MJX data with the robot's free joint held inside the outer wall (``_at_walls``)."""
    q, v = world.scene.robot_qpos(0), world.scene.robot_qvel(0)
    xy, vxy = _at_walls(data.qpos[q.start:q.start + 2], data.qvel[v.start:v.start + 2])
    return data.replace(qpos=data.qpos.at[q.start:q.start + 2].set(xy),
                        qvel=data.qvel.at[v.start:v.start + 2].set(vxy))


def _start_pose(world: loop.LoopWorld, qpos: jax.Array) -> jax.Array:
    """(3,) the robot's (x, y, yaw) in a qpos at rest (its free joint)."""
    q = qpos[world.scene.robot_qpos(0)]
    return jnp.stack([q[0], q[1], 2.0 * jnp.arctan2(q[6], q[3])])


def _goal(ball, field: fieldlib.Field):
    """() int32: +1 when the ball is past the +x goal line between the posts, -1 at -x."""
    inside = jnp.abs(ball[1]) < field.goal_width / 2
    return jnp.where(inside & (ball[0] > field.length / 2 + field.ball_radius), 1,
                     jnp.where(inside & (ball[0] < -field.length / 2 - field.ball_radius),
                               -1, 0)).astype(jnp.int32)


def _game(cfg: ScenarioConfig, state: loop.LoopState) -> GameInfo:
    """The one robot's GameInfo (leading axis 1): the goalie is player 0, else 1."""
    index = 0 if cfg.name == "goalie" else 1
    return GameInfo(time=state.time[None], own_score=jnp.zeros(1, jnp.int32),
                    opp_score=jnp.zeros(1, jnp.int32), attack_sign=jnp.ones(1),
                    player_index=jnp.full(1, index, jnp.int32), seed=jnp.zeros(1, jnp.uint32))


def _record(world: loop.LoopWorld, state: loop.LoopState, info: loop.StepInfo) -> Trace:
    ball = loop.ball_position(world, state)
    return Trace(pose=loop.true_poses(world, state)[0],
                 estimate=world.agent.pose_estimate(jax.tree.map(lambda x: x[0], state.agents)),
                 ball=ball, lost=state.agents.lost[0], sensing=state.agents.sensing[0],
                 ball_seen=state.agents.ball_seen[0],
                 ball_visible=info.ball_visible[0], holding=state.motion.holding[0],
                 goal=_goal(ball, fieldlib.DEFAULT_FIELD),
                 out=referee.ball_out(ball[:2], fieldlib.DEFAULT_FIELD),
                 kick=state.command.kick[0],
                 ball_belief=_belief_ball(state.agents.belief)[0], odometry=info.odometry[0],
                 seen=jax.tree.map(lambda x: x[0], state.agents.seen))


def _put_back(cfg: ScenarioConfig, ball: jax.Array, out: jax.Array) -> jax.Array:
    """(2,) where the ball (3,) goes after a frame (``out`` () bool; the striker attacks
    +x, so an out ball moves back toward -x)."""
    to = referee.replacement_point(ball[:2], jnp.float32(1.0), fieldlib.DEFAULT_FIELD)
    return jnp.where(out & (cfg.name == "striker") & cfg.ball_out, to, ball[:2])


def _place_ball(world: loop.LoopWorld, data, xy):
    """The ball's free joint moved to ``xy`` (2,) on the carpet, at rest."""
    r = fieldlib.DEFAULT_FIELD.ball_radius
    qpos = data.qpos.at[BALL_QPOS.start:BALL_QPOS.start + 3].set(jnp.append(xy, r))
    return data.replace(qpos=qpos, qvel=data.qvel.at[BALL_QVEL].set(0.0))


def _belief_ball(belief) -> jax.Array:
    """(R, 2) the ball in each robot's belief, robot frame (players may wrap the world
    model in their belief)."""
    return getattr(belief, "wm", belief).rel[:, wmlib.BALL]


def kidnap_frame(cfg: ScenarioConfig) -> int:
    """The camera frame before which the robot is teleported (-1: never)."""
    return int(cfg.kidnap_at / frame_period()) if cfg.name == "kidnap" else -1


def run_world(world: loop.LoopWorld, cfg: ScenarioConfig, key: jax.Array, qpos: jax.Array,
              ball_vel: jax.Array, kidnap: jax.Array) -> Trace:
    """One world's whole run in MJX from ``qpos`` (nq,) with the ball rolling at
    ``ball_vel`` (2,) m/s: (T,) records. Jittable and vmappable over worlds."""
    strategies = jax.tree.map(lambda x: x[None], _player(cfg)[1])
    known = _start_pose(world, qpos)[None] if cfg.known_start else None
    state = loop.init_state(world, key, qpos, strategies, known)
    state = state.replace(data=state.data.replace(qvel=state.data.qvel.at[0:2].set(ball_vel)))
    when = kidnap_frame(cfg)

    def frame(state, k):
        data = jax.lax.cond(k == when, lambda d: _teleport(world, d, kidnap), lambda d: d,
                            state.data)
        state, info = loop.step(world, state.replace(data=data), _game(cfg, state))
        state = state.replace(data=_stop_at_walls(world, state.data))
        rec = _record(world, state, info)
        to = _put_back(cfg, rec.ball, rec.out)
        moved = jnp.any(to != rec.ball[:2])
        state = state.replace(data=jax.lax.cond(moved, lambda d: _place_ball(world, d, to),
                                                lambda d: d, state.data))
        return state, rec

    return jax.lax.scan(frame, state, jnp.arange(cfg.frames))[1]


@functools.lru_cache(maxsize=8)
def _compiled_frame(world: loop.LoopWorld, cfg: ScenarioConfig):
    """The jitted, world-batched init, robot tick and record of a scenario and its C
    MuJoCo physics (compiled once per world and config)."""
    strategies = jax.tree.map(lambda x: x[None], _player(cfg)[1])
    init = jax.jit(jax.vmap(lambda k, d: loop.init_robots(
        world, k, d, strategies, _start_pose(world, d.qpos)[None] if cfg.known_start else None)))
    tick = jax.jit(jax.vmap(lambda s: loop.robots_tick(world, s, _game(cfg, s))))
    record = jax.jit(jax.vmap(lambda s, i: _record(world, s, i)))
    return init, tick, record, loop.MujocoPhysics(world)


def run_mujoco(world: loop.LoopWorld, cfg: ScenarioConfig, keys: jax.Array, qpos: np.ndarray,
               ball_vel: np.ndarray, kidnap: np.ndarray, progress: bool = True) -> Trace:
    """Every world through the C MuJoCo path (``closed_loop.MujocoPhysics``): the same
    frames as ``run_world``, with physics on CPU threads. Returns (W, T) records (with
    ``cfg.stop_scored``, those after every world scored repeat the last one)."""
    init, tick, record, physics = _compiled_frame(world, cfg)
    qvel = np.zeros((len(qpos), world.scene.model.nv))
    qvel[:, 0:2] = ball_vel
    phys = physics.start(qpos, qvel)
    state = init(keys, physics.kinematics(phys))
    q = world.scene.robot_qpos(0)
    v = world.scene.robot_qvel(0)
    nq = world.scene.model.nq
    records = []
    scored = np.zeros(len(qpos), bool)
    for k in tqdm(range(cfg.frames), desc=f"{cfg.name} ({cfg.localization})", unit="frame",
                  disable=not progress):
        if cfg.stop_scored and cfg.name == "striker" and scored.all():
            records.append(records[-1])
            continue
        if k == kidnap_frame(cfg):  # FULLPHYSICS layout: time, qpos, qvel, ...
            phys = phys.copy()
            phys[:, 1 + q.start:1 + q.start + 2] = kidnap[:, :2]
            yaw = kidnap[:, 2]
            phys[:, 1 + q.start + 3:1 + q.start + 7] = np.stack(
                [np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], -1)
            phys[:, 1 + nq + v.start:1 + nq + v.start + 6] = 0.0
        phys, state, info = physics.frame(phys, state, tick)
        phys = phys.copy()  # FULLPHYSICS: the robot's free joint x, y and their velocity
        at_q = slice(1 + q.start, 1 + q.start + 2)
        at_v = slice(1 + nq + v.start, 1 + nq + v.start + 2)
        phys[:, at_q], phys[:, at_v] = _at_walls(phys[:, at_q], phys[:, at_v])
        records.append(record(state, info))
        out = np.asarray(records[-1].out) & (cfg.name == "striker") & cfg.ball_out
        if out.any():  # the referee puts the ball back (FULLPHYSICS: time, qpos, qvel)
            ball = np.asarray(records[-1].ball)
            phys = phys.copy()
            phys[out, 1 + BALL_QPOS.start:1 + BALL_QPOS.start + 2] = np.asarray(jax.vmap(
                functools.partial(_put_back, cfg))(jnp.asarray(ball), jnp.asarray(out)))[out]
            phys[out, 1 + BALL_QPOS.start + 2] = fieldlib.DEFAULT_FIELD.ball_radius
            phys[out, 1 + nq + BALL_QVEL.start:1 + nq + BALL_QVEL.stop] = 0.0
        scored |= np.asarray(records[-1].goal) == 1
    return jax.tree.map(lambda *x: np.stack([np.asarray(a) for a in x], axis=1), *records)


def initial_qpos(world: loop.LoopWorld, cfg: ScenarioConfig):
    """(W, nq) starting qpos and (W, nv) qvel (the goalie's shots), (W, 3) kidnaps."""
    robots, balls, vels, kidnaps = placements(cfg)
    qpos = np.stack([world.scene.place(r[None], b) for r, b in zip(robots, balls, strict=True)])
    return qpos, vels, kidnaps


def frame_period() -> float:
    """s between camera frames of the loop."""
    return loop.MOTION_FRAMES * 0.008


def run(cfg: ScenarioConfig, world: loop.LoopWorld | None = None,
        progress: bool = True) -> Trace:
    """Every world of the scenario (leading axes (W, T)), sharded over all devices: in
    MJX, or through C MuJoCo on the CPU (``cfg.physics``; the physics on host threads,
    so one process only)."""
    world = world or make_world(cfg)
    qpos, vels, kidnaps = initial_qpos(world, cfg)
    keys = jax.vmap(lambda w: jax.random.fold_in(jax.random.key(cfg.seed), w))(
        jnp.arange(cfg.worlds))
    if cfg.resolved_physics == "mujoco":
        # The robots' ticks run sharded over the devices (keys sharded, so is the state
        # grown from them); C MuJoCo steps the padded worlds on the host. Batches of
        # ``cfg.batch`` worlds (the last one padded) share one compiled tick.
        step = cfg.batch or cfg.worlds
        size = distributed.padded_size(step)
        traces = []
        for b in tqdm(range(0, cfg.worlds, step), desc="batches", unit="batch",
                      disable=not progress or step >= cfg.worlds):
            part = slice(b, b + step)
            n = len(qpos[part])
            trace = run_mujoco(world, cfg, distributed.shard(keys[part], size), *distributed.pad(
                (qpos[part], vels[part], kidnaps[part]), size), progress)
            traces.append(jax.tree.map(lambda x, n=n: x[:n], trace))
        return jax.tree.map(lambda *x: np.concatenate(x), *traces)
    batch = (keys, qpos.astype(np.float32), vels.astype(np.float32),
             kidnaps.astype(np.float32))
    return distributed.batch_map(lambda b: run_world(world, cfg, *b), batch)


TRACE_FORMAT = "aibojax.scenario_trace"
TRACE_SCHEMA_VERSION = 2
# Fields that schema 2 added; a schema-1 file (no header) loads with them None.
SCHEMA_2_FIELDS = ("out", "kick", "ball_belief")


def save_trace(path, trace: Trace) -> None:
    """Write a trace (NumPy leaves) to a compressed ``.npz``, atomically: one array per
    leaf, named by its path (``.pose``, ``.seen.beacons``, ...), and a JSON ``header``
    with ``format`` = ``TRACE_FORMAT`` and ``schema_version`` = ``TRACE_SCHEMA_VERSION``."""
    leaves, _ = jax.tree_util.tree_flatten_with_path(trace)
    arrays = {jax.tree_util.keystr(k): np.asarray(v) for k, v in leaves}
    write_npz_with_header(path, arrays, {"format": TRACE_FORMAT,
                                         "schema_version": TRACE_SCHEMA_VERSION})


def load_trace(path) -> Trace:
    """A trace written by ``save_trace`` (NumPy leaves). Files of schema 1 (written before
    the header, without ``SCHEMA_2_FIELDS``) load with those fields None. ``TableError``
    names a missing field or a wrong header."""
    data = read_npz(path, "scenario trace")
    if "header" in data:
        header = pop_json_header(data, path)
        check_header(header, path, TRACE_FORMAT, TRACE_SCHEMA_VERSION)
        absent = ()
    else:
        absent = SCHEMA_2_FIELDS
    names = [f.name for f in dataclasses.fields(Trace) if f.name != "seen"]
    template = Trace(**dict.fromkeys(names, 0), seen=empty_percepts())
    paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    leaves = []
    for k, _ in paths:
        name = jax.tree_util.keystr(k)
        if name not in data and name[1:] not in absent:
            raise TableError(f"{path}: field {name[1:]!r} is missing from the scenario trace")
        leaves.append(data.get(name))
    return jax.tree_util.tree_unflatten(treedef, leaves)


@functools.lru_cache(maxsize=8)
def _replayer(method: str, size: int, known_start: bool):
    """Jitted, world-batched localization over recorded inputs (compiled once per method,
    size and start)."""
    loc = make_localizer(method, size)

    def one(params, key, odometry, seen, start):
        run = LocRun(poses=jnp.zeros_like(odometry), odometry=odometry, percepts=seen)
        return run_localizer(loc, params, key, run, start if known_start else None)[0]

    return jax.jit(jax.vmap(one, in_axes=(None, 0, 0, 0, 0)))


def replay_localization(cfg: ScenarioConfig, trace: Trace, method: str, size: int,
                        params: LocalizationParams | None = None) -> np.ndarray:
    """(W, T, 3) the pose estimates of localizer ``method``/``size`` run on a trace's
    recorded odometry and observations (``Trace.odometry``, ``Trace.seen``), from global
    uncertainty or, with ``cfg.known_start``, the true start. Run with the method that
    drove the loop, this reproduces the loop's own estimates without rendering, vision
    or physics; with another, it says what that method makes of the same inputs."""
    keys = jax.vmap(lambda w: jax.random.fold_in(jax.random.key(cfg.seed), w))(
        jnp.arange(trace.pose.shape[0]))
    replay = _replayer(method, size, cfg.known_start)
    return np.asarray(replay(params or localization_params(cfg), keys,
                             jnp.asarray(trace.odometry), jax.tree.map(jnp.asarray, trace.seen),
                             jnp.asarray(trace.pose[:, 0])))


def true_odometry(trace: Trace) -> np.ndarray:
    """(W, T, 3) the true motion that each frame's odometry reading measured (dx, dy m in
    the robot frame at its start, dtheta rad; ``Trace.odometry``): the robot senses
    before it moves, so frame k reads the motion of frame k - 1, from the pose after
    frame k - 2 to the pose after frame k - 1 (zero for the first two frames)."""
    pose = np.asarray(trace.pose, np.float64)
    moved = np.asarray(loop.relative_motion(pose[:, :-1], pose[:, 1:]))
    return np.concatenate([np.zeros_like(pose[:, :2]), moved[:, :-1]], 1)


def summarize(cfg: ScenarioConfig, trace: Trace) -> dict:
    """Success rate with its Wilson 95% interval, times, localization error (median and
    95th percentile over all frames after the first 2 s) and ball recall in the loop.
    Kidnap: the time from the kidnap until the estimate comes within
    ``recovered_within`` of the truth and stays there ``recovered_hold``; success is
    recovery within 10 s."""
    dt = frame_period()
    goal = np.asarray(trace.goal)
    err = np.linalg.norm(np.asarray(trace.estimate)[..., :2] - np.asarray(trace.pose)[..., :2],
                         axis=-1)
    w, t = err.shape
    first = np.where(goal != 0, np.arange(t), t).min(axis=1)
    scored = goal[np.arange(w), np.minimum(first, t - 1)]
    if cfg.name == "striker":
        success = (first < t) & (scored == 1)
        times = (first[success] + 1) * dt
    elif cfg.name == "goalie":
        success = ~np.any(goal == -1, axis=1)
        times = np.array([])
    elif cfg.name == "kidnap":
        k0 = kidnap_frame(cfg)
        hold = max(1, int(round(cfg.recovered_hold / dt)))
        rec = recovery_steps(err, k0, cfg.recovered_within, hold)
        times = rec[np.isfinite(rec)] * dt
        success = rec * dt <= 10.0
    else:
        success = np.median(err[:, min(int(2 / dt), t // 2):], axis=1) <= 0.2
        times = np.array([])
    settled = err[:, min(int(2 / dt), t // 2):]
    visible = np.asarray(trace.ball_visible) > 0.5
    seen = np.asarray(trace.ball_seen)
    n = int(success.sum())
    return {
        "scenario": cfg.name, "localization": cfg.localization, "worlds": w,
        "seconds": cfg.seconds, "success": n, "success_rate": n / w,
        "success_ci95": list(wilson_interval(n, w)),
        "time_s_median": float(np.median(times)) if times.size else None,
        "time_s_p95": float(np.percentile(times, 95)) if times.size else None,
        "loc_error_m_median": float(np.median(settled)),
        "loc_error_m_p95": float(np.percentile(settled, 95)),
        "lost_fraction": float(np.asarray(trace.lost).mean()),
        "holding_fraction": float(np.asarray(trace.holding).mean()),
        "sensing_fraction": float(np.asarray(trace.sensing).mean()),
        "ball_recall": float(seen[visible].mean()) if visible.any() else None,
        "ball_visible_frames": int(visible.sum()),
        # None for a schema-1 trace, which did not record them (``load_trace``).
        "ball_out_frames": None if trace.out is None else int(np.asarray(trace.out).sum()),
        "kicks": None if trace.kick is None else _kicks(np.asarray(trace.kick)),
    }


def _kicks(kick: np.ndarray) -> int:
    """Kicks started in (W, T) commanded kicks (``NO_KICK`` < 0 between them)."""
    return int(np.sum((kick[:, 1:] >= 0) & (kick[:, :-1] < 0)) + np.sum(kick[:, 0] >= 0))
