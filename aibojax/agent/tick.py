"""One robot's tick: sensors -> vision -> observations -> localization -> belief ->
decision -> command (Impossibles 2007 report, chapter 2, Figure 2-1).

``make_agent`` binds the static parts (vision tables, localizer, player, sizes) and
returns an ``Agent`` of two pure functions:

    state = agent.init(key, strategy_params, team)
    state, command = agent.step(state, sensors, game_info)

``step`` is unbatched and jittable; ``jax.vmap`` runs many robots. It runs once per
camera frame (30 Hz on the ERS-7); the motion controller turns the command into joint
targets every 8 ms in between.

Active perception (report sections 5.4 and 7.4): when localization asks for more
sensing (PLPDL's ``request_sensing``) the head sweeps for landmarks while the robot goes
on with what it decided, except when the ball is near (``track_ball_within``): then the
head keeps tracking the ball. A robot whose estimate has spread wider than
``lost_spread`` for ``lost_after`` s is lost: the head sweeps, the robot turns in place to
bring landmarks into view (unless it knows where the ball is and its player plays the
ball, ``lost_plays_ball``: then it plays the ball, its head scanning while the ball is
not near), and the
belief's pose reliability is zero. (PLPDL's spread comes and goes with each frame's
sensor densities mixed in, wider than the error: over 1 m in about 40% of the frames of
a walk whose error stays near 0.1 m; a moment's spread is no reason to stop.) Otherwise
the head tracks the ball the belief holds through the motion controller's Look (report
section 6.4: the head aims at a ground point, lowering the neck for a near ball;
``AgentState.look``), or, when the ball is unreliable, follows the player's own head
choice (a scan for it). A robot near the ball that has found no goal or beacon for
``relocalize_after`` s stops and sweeps its head once (``scan_period``), then goes back
to the ball: with the head on the ball it sees few landmarks, and its heading drifts on
leg odometry (which misses turns) while it walks round the ball to its kick spot; the
sweep gives the localizer landmarks again (report section 5.4: active perception when
localization needs data). A ball believed that near but not seen for ``search_near_after``
s is looked for near the robot: the head looks down at ground points that sweep across
in front of it (``NEAR_SEARCH``), whatever else the head was asked to do. The standing
head (and its scan) sees no ground nearer than 0.67 m (the image's bottom edge): in a
C MuJoCo closed loop of 32 striker worlds a ball 0.15-0.45 m from a robot that had not
seen it for 2 s lay in none of its 714 images while the robot turned about it, and
balls kicked against the goal's frame that bounced back 0.4-0.9 m behind the kicker
lay in none of its images for 4-6 s of turning. A frame with non-finite sensor values
counts as lost and changes nothing else.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.agent.belief_input import belief_input
from aibojax.agent.sensors import Sensors, camera_in_robot_frame
from aibojax.belief import model as wmlib
from aibojax.field import DEFAULT_FIELD as FIELD
from aibojax.localization import LocalizationParams, make_localizer
from aibojax.localization.from_vision import drop_centre_circle, observations_from_vision
from aibojax.localization.observation import empty_percepts
from aibojax.robot import constants as C
from aibojax.types import (
    Command,
    GameInfo,
    LandmarkObservations,
    Localizer,
    Player,
    VisionPercepts,
)
from aibojax.vision.pipeline import DEFAULT_PIPELINE, PipelineParams, VisionTables, perceive

CAMERA_PERIOD = 1.0 / 30.0  # s, the ERS-7 camera's frame period
# Robot-frame ground points (m) of the search for a near ball: ahead, and across by
# up to the amplitude, one sweep a ``scan_period`` (about 45 degrees either way). Aimed
# 0.45 m ahead, the standing robot's image spans the ground from 0.28 to 1.5 m.
NEAR_SEARCH = (0.45, 0.45)


@dataclasses.dataclass(frozen=True)
class AgentConfig:
    """Static settings of the robot tick.

    localization: method name of ``aibojax.localization.METHODS``, or ``"oracle"`` (the
    true pose, a baseline); localization_size: its size (break points, cm or particles).
    lost_spread: m, position spread beyond which, held for ``lost_after`` s, the robot
    counts itself lost.
    track_ball_within: m, a ball this near keeps the head on it whatever localization
    asks. scan_period: s, one sweep of the landmark scan; scan_turn: turn fraction while
    lost. lost_plays_ball: a lost robot that knows where the ball is plays it rather than
    stopping to turn (off for a player that does not play the ball, such as the waypoint
    walk of the localization scenarios: lost, it would walk on blind). search_near_after:
    s a ball believed within ``track_ball_within`` goes unseen before the head looks for
    it at the feet (0: never). relocalize_after:
    s without a goal or beacon found after which a robot near the ball stops for one
    head sweep (0: never; the oracle, which knows its pose, never does). frame_period: s
    between ticks.
    """

    localization: str = "plpdl"
    localization_size: int = 32
    lost_spread: float = 0.5
    lost_after: float = 1.0
    track_ball_within: float = 0.6
    scan_period: float = 2.0
    scan_turn: float = 0.2  # the learned walk turns the wrong way beyond about 0.2
    lost_plays_ball: bool = True
    search_near_after: float = 2.0
    relocalize_after: float = 2.0
    frame_period: float = CAMERA_PERIOD


def holds_with_chin(strategy: Any) -> jax.Array:
    """() bool: a press of the chin sensor means a ball held under the chin. Not for a
    player whose params play approach-and-kick (``approach_kick``, the default player's
    kick play): it never takes the ball under its chin, and a ball near its kick's spot
    beside the head presses the sensor (measured in a 4v4 match: the ball 7 cm off
    across from where a held ball lies), so the camera's ball stands."""
    return ~jnp.asarray(getattr(strategy, "approach_kick", False), bool)


@struct.dataclass
class AgentState:
    """One robot's memory between ticks.

    loc: the localizer's state ((3,) pose for the oracle); belief: the player's belief
    (its world model); time: () s of play; strategy: the player's params pytree;
    team: () int32 0 red, 1 blue; lost: () bool, set by the last tick; spread_frames: ()
    int32 consecutive ticks the estimate's spread has been over the lost threshold;
    sensing: () bool,
    localization asked for more sensing in the last tick; ball_seen: () bool
    and landmarks_seen: () int32 (goals and beacons found) in the last frame;
    seen: the ``LandmarkObservations`` of the last frame's vision;
    landmark_time: () s, the game time vision last found a goal or beacon (the start
    counts as one);
    look: (2,) m, the ground point the head should aim at, robot frame (the ball as the
    belief holds it, or a point of the search at the feet), used by the motion
    controller where look_valid () bool;
    frames: () int32 ticks run; key: PRNG key.
    """

    loc: Any
    belief: wmlib.WorldModel
    time: jax.Array
    strategy: Any
    team: jax.Array
    lost: jax.Array
    spread_frames: jax.Array
    sensing: jax.Array
    ball_seen: jax.Array
    landmarks_seen: jax.Array
    seen: LandmarkObservations
    landmark_time: jax.Array
    look: jax.Array
    look_valid: jax.Array
    frames: jax.Array
    key: jax.Array


@dataclasses.dataclass(frozen=True, eq=False)
class Agent:
    """The bound robot tick (static: close over it, do not pass it through jit)."""

    config: AgentConfig
    localizer: Localizer | None  # None for the oracle
    player: Player
    tables: VisionTables
    pipeline: PipelineParams
    loc_params: LocalizationParams

    def init(self, key: jax.Array, strategy: Any, team: int | jax.Array,
             pose: jax.Array | None = None) -> AgentState:
        """A robot that has seen nothing yet; ``pose`` (3,) starts localization from a
        known pose (kick-off positions), else from global uncertainty."""
        k_loc, k_run = jax.random.split(key)
        if self.localizer is None:
            loc = jnp.zeros(3, jnp.float32) if pose is None else jnp.asarray(pose, jnp.float32)
        else:
            loc = self.localizer.init(k_loc, self.loc_params, pose)
        return AgentState(loc=loc, belief=self.player.init(), time=jnp.zeros((), jnp.float32),
                          strategy=strategy, team=jnp.asarray(team, jnp.int32),
                          lost=jnp.asarray(pose is None),
                          spread_frames=jnp.int32(self._lost_frames if pose is None else 0),
                          sensing=jnp.asarray(pose is None),
                          ball_seen=jnp.asarray(False),
                          landmarks_seen=jnp.zeros((), jnp.int32), seen=empty_percepts(),
                          landmark_time=jnp.zeros((), jnp.float32),
                          look=jnp.zeros(2, jnp.float32), look_valid=jnp.asarray(False),
                          frames=jnp.zeros((), jnp.int32), key=k_run)

    def placed(self, state: AgentState, pose: jax.Array) -> AgentState:
        """The robot after the referee put it at ``pose`` (3,) (field frame; the rules'
        kick-off, parking or re-entry place, which the game controller's state tells the
        robot, as at the first kick-off): its localization starts there again and its
        world model over (what it held moved with no odometry, and after a goal the
        ball is at the centre spot); its strategy, team and clock stay."""
        k_loc, k_run = jax.random.split(state.key)
        if self.localizer is None:
            loc = jnp.asarray(pose, jnp.float32)
        else:
            loc = self.localizer.init(k_loc, self.loc_params, pose)
        return state.replace(loc=loc, belief=self.player.init(), lost=jnp.asarray(False),
                             spread_frames=jnp.int32(0), sensing=jnp.asarray(False),
                             ball_seen=jnp.asarray(False), landmark_time=state.time,
                             look_valid=jnp.asarray(False), key=k_run)

    def step(self, state: AgentState, sensors: Sensors,
             game: GameInfo) -> tuple[AgentState, Command]:
        """One camera frame: returns the new state and the command for motion."""
        ok, sensors = sanitized(sensors)
        cam = camera_in_robot_frame(sensors.leg_joints, sensors.head_joints, sensors.gravity)
        percepts = perceive(sensors.image, cam, self.tables, self.pipeline)
        return self.after_vision(state, sensors, percepts, game, ok)

    def after_vision(self, state: AgentState, sensors: Sensors, percepts: VisionPercepts,
                     game: GameInfo, ok: jax.Array) -> tuple[AgentState, Command]:
        """The part of ``step`` after vision: ``sensors`` as ``sanitized`` leaves them,
        ``ok`` () bool its flag, ``percepts`` this frame's vision."""
        cfg = self.config
        k_next, k_move, k_sense = jax.random.split(state.key, 3)
        # Arcs of the centre circle are no field lines: dropped where the last estimate
        # puts them (``from_vision.drop_centre_circle``).
        lines = drop_centre_circle(percepts.lines, self.pose_estimate(state),
                                   FIELD.centre_circle_radius, ~state.lost)
        obs = observations_from_vision(percepts.replace(lines=lines))
        loc, pose, spread = self._localize(state.loc, sensors, obs, k_move, k_sense)
        loc = jax.tree.map(lambda new, old: jnp.where(ok, new, old), loc, state.loc)
        wide = jnp.max(spread[:2]) > cfg.lost_spread
        spread_frames = jnp.where(ok, jnp.where(wide, state.spread_frames + 1, 0),
                                  state.spread_frames).astype(jnp.int32)
        lost = (spread_frames >= self._lost_frames) | ~ok
        sensing = _requests_sensing(loc) | lost
        pose_reliability = jnp.where(
            lost, 0.0, jnp.clip(1.0 - jnp.max(spread[:2]) / cfg.lost_spread, 0.0, 1.0))

        seen = belief_input(percepts, game.time, pose, pose_reliability, state.team,
                            sensors.chin & ok & holds_with_chin(state.strategy),
                            sensors.odometry)
        seen = seen.replace(seen=seen.seen & ok)
        belief = self.player.sense(state.belief, seen, sensors.inbox)
        command = self.player.decide(state.strategy, belief, game)
        wm = getattr(belief, "wm", belief)  # players may wrap the world model in their belief
        ball_known = wmlib.usable(wm)[wmlib.BALL]
        ball_near = ball_known & (jnp.linalg.norm(wm.rel[wmlib.BALL]) < cfg.track_ball_within)
        plays_ball = ball_known & cfg.lost_plays_ball
        lm = percepts.landmarks
        landmarks = (jnp.sum(lm.goals_found) + jnp.sum(lm.beacons_found)) * ok
        landmark_time = jnp.where(landmarks > 0, game.time, state.landmark_time)
        search = ball_near & self._search_due(game.time - wm.last_update[wmlib.BALL],
                                              command)
        relocalize = ball_near & ~search & self._relocalize_due(game.time - landmark_time)
        command = _active_perception(command, lost & ~plays_ball,
                                     (sensing & ~ball_near) | relocalize, relocalize,
                                     game.time, cfg)
        # The head follows the ball unless it scans (for landmarks or for the ball), or
        # looks for a near ball at the feet.
        track = ball_known & ~command.looking & ~search
        look = jnp.where(search, jnp.stack([NEAR_SEARCH[0],
                                            NEAR_SEARCH[1] * _sweep(game.time, cfg)]),
                         wm.rel[wmlib.BALL])
        state = state.replace(
            loc=loc, belief=belief, time=game.time, lost=lost, spread_frames=spread_frames,
            sensing=sensing,
            ball_seen=percepts.ball.found & ok,
            landmarks_seen=landmarks, seen=obs, landmark_time=landmark_time,
            look=look.astype(jnp.float32), look_valid=track | search,
            frames=state.frames + 1, key=k_next)
        return state, command

    def _search_due(self, ball_age: jax.Array, command: Command) -> jax.Array:
        """() bool: the ball, last seen ``ball_age`` () s ago, is looked for at the feet
        (not while a kick or a held ball has the head)."""
        wait = self.config.search_near_after
        if wait <= 0:
            return jnp.asarray(False)
        return (ball_age >= wait) & (command.kick < 0) & ~command.owns_ball

    def _relocalize_due(self, age: jax.Array) -> jax.Array:
        """() bool: ``age`` () s after the last goal or beacon found, the robot is in a
        re-localizing sweep: one ``scan_period`` after each ``relocalize_after`` s
        without a landmark (a sweep that finds none gives way to the play again)."""
        wait, sweep = self.config.relocalize_after, self.config.scan_period
        if self.localizer is None or wait <= 0:
            return jnp.asarray(False)
        return (age >= wait) & (age % (wait + sweep) >= wait)

    @property
    def _lost_frames(self) -> int:
        """Ticks of a wide spread after which the robot is lost (at least one)."""
        return max(1, round(self.config.lost_after / self.config.frame_period))

    def pose_estimate(self, state: AgentState) -> jax.Array:
        """(3,) the robot's own pose estimate (x, y, theta) after its last tick."""
        if self.localizer is None:
            return state.loc
        return self.localizer.estimate(state.loc)[0]

    def _localize(self, loc, sensors: Sensors, obs: LandmarkObservations, k_move, k_sense):
        """(new localizer state, pose (3,), spread (3,))."""
        if self.localizer is None:
            return sensors.oracle_pose, sensors.oracle_pose, jnp.zeros(3)
        loc = self.localizer.motion_update(loc, sensors.odometry, k_move)
        loc = self.localizer.sensor_update(loc, obs, k_sense)
        pose, spread = self.localizer.estimate(loc)
        return loc, pose, spread


def sanitized(sensors: Sensors) -> tuple[jax.Array, Sensors]:
    """(ok () bool: every float the robot sensed is finite (a glitch skips the frame),
    the sensors with non-finite floats set to 0)."""
    leaves = [sensors.leg_joints, sensors.head_joints, sensors.gravity, sensors.odometry]
    ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in leaves]))
    return ok, jax.tree.map(lambda a: jnp.where(jnp.isfinite(a), a, 0)
                            if jnp.issubdtype(a.dtype, jnp.floating) else a, sensors)


def _requests_sensing(loc: Any) -> jax.Array:
    """() bool: the localizer asks for more sensor data (methods without the flag never)."""
    request = getattr(loc, "request_sensing", None)
    return jnp.asarray(False) if request is None else request


def _sweep(time: jax.Array, cfg: AgentConfig) -> jax.Array:
    """() in [-1, 1] at game time ``time`` () s: where the head's sweeps are, one each
    ``cfg.scan_period`` (the landmark scan's pan, the near-ball search's ground point)."""
    return jnp.sin(2.0 * jnp.pi * time / cfg.scan_period)


def _active_perception(command: Command, lost: jax.Array, scan: jax.Array, halt: jax.Array,
                       time: jax.Array, cfg: AgentConfig) -> Command:
    """The head sweeps its whole pan range where ``scan``; a ``lost`` robot also stops and
    turns in place, a ``halt`` one stands. A chosen kick (a blocking skill) or a held
    ball is never overridden."""
    sweep = _sweep(time, cfg) * jnp.float32(C.HEAD_JOINT_RANGE[1][1])
    free = (command.kick < 0) & ~command.owns_ball
    turning = free & lost
    standing = free & halt & ~lost
    scanning = free & (scan | lost)
    return command.replace(
        head_pan=jnp.where(scanning, sweep, command.head_pan),
        speed=jnp.where(turning | standing, 0.0, command.speed),
        turn=jnp.where(turning, cfg.scan_turn, jnp.where(standing, 0.0, command.turn)),
        looking=command.looking | scanning,
    )


def make_agent(player: Player, tables: VisionTables, config: AgentConfig = AgentConfig(),
               loc_params: LocalizationParams | None = None,
               pipeline: PipelineParams = DEFAULT_PIPELINE) -> Agent:
    """Bind a player and vision tables to the robot tick (see the module docstring)."""
    localizer = (None if config.localization == "oracle"
                 else make_localizer(config.localization, config.localization_size))
    return Agent(config=config, localizer=localizer, player=player, tables=tables,
                 pipeline=pipeline, loc_params=loc_params or LocalizationParams())
