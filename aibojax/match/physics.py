"""The physics match: 1 to 4 closed-loop ERS-7s per side and a ball in MuJoCo.

Every robot runs the whole robot tick of ``aibojax.sim.closed_loop`` (camera image ->
vision -> localization -> belief -> its team's ``Player`` -> command -> motion
controller, which also gets fallen robots up, Impossibles 2007 report, chapter 2) with
its team's strategy params. Teammates talk through the lossy channel with dead-link
detection exactly as in the abstract match (``abstract.receive`` / ``abstract.send``,
Impossibles 2007 report, sections 8.1 and 8.2): the broadcasts a robot composes with
``player.tell`` from its belief and command in one camera frame are the next frame's
inbox of its teammates; one camera frame (32 ms) is one communication cycle.

The referee (``aibojax.match.referee``) judges after every camera frame: a goal when
the whole ball is over the goal line between the posts (restart from the kick-off
places, the conceding team kicking off), a ball out replaced at the rule's point and at
rest, half time with ends changed (``GameInfo.attack_sign`` per team and half), and a
robot that stays down longer than ``down_seconds`` or leaves the field taken off for
``removal_seconds`` (parked outside the arena, switched off) and put back at the
re-entry point. Teleports (kick-off, replacement, removal, re-entry) act on the physics
state directly; the robots are not told, as on a real field. Robots can also be
switched off for the whole match (``MatchParams.robot_off``: they stand, never send) or
lose only their radio (``radio_off``: they play but never send).

Robots r0..r{n-1} of ``build_scene(2 * per_side)``: the first ``per_side`` are team 0
(red), the rest team 1 (blue); robot k of a team is its player k (player 0 the goalie).

Two paths, the same frames: ``run_mujoco`` (C MuJoCo on CPU threads, a host loop over
frames) and ``PhysicsMatch.run_batch`` (MJX: ``PhysicsMatch.step`` vmapped over matches
in one jitted frame loop, for accelerators; ``mjx_program`` plays whole matches); both
can record a replay, and ``play_batches`` runs a schedule of matches on either.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import field

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from tqdm import tqdm

from aibojax import field as fieldlib
from aibojax.agent import AgentConfig, make_agent
from aibojax.belief import model as wmlib
from aibojax.comm import channel as chlib
from aibojax.comm import link as linklib
from aibojax.config import checked, in_range, one_of, positive
from aibojax.match import abstract, referee
from aibojax.match.config import CommConfig, probe_lead
from aibojax.motion.controller import FALL_UP_Z, learned_controller
from aibojax.robot import constants as C
from aibojax.sim import closed_loop as loop
from aibojax.sim.scene import SCENE_SETTINGS, build_scene
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.types import GameInfo
from aibojax.vision.default_tables import load_default_tables


@dataclasses.dataclass(frozen=True)
@checked
class PhysicsMatchConfig:
    """One physics match. per_side: robots per team (1-4). half_seconds: s per half.
    localization: the robots' localizer (``aibojax.agent.AgentConfig``); localization_size
    its size. comm: the channel and link tracking (cycles are camera frames).
    touch_radius: m, a robot whose torso centre is this close to the ball touches it
    (the team that touched last decides where an out ball goes). down_seconds: s a robot
    may stay fallen (its get-up skills take at most about 4 s) before the referee
    removes it for removal_seconds. physics: the scene's physics settings
    (``aibojax.sim.scene.SCENE_SETTINGS``): "scene_fast" (Newton) for C MuJoCo on the CPU,
    "scene_cg" (conjugate gradients, no nv x nv factorization) for MJX on accelerators.
    play: what the robot going for the ball does, for every strategy
    (``MatchConfig.play``): "kick" (default) walks behind the ball and kicks it at the
    goal from the kick's spot; "dribble" takes it under the chin and walks it in (which
    this physics' walk hardly can: about 0.1 m/s, and it walks over the ball)."""

    per_side: int = field(default=2, metadata=in_range(1, 4))
    half_seconds: float = field(default=600.0, metadata=positive())
    localization: str = field(default="plpdl",
                              metadata=one_of("plpdl", "mcl_srl", "mcl", "markov", "oracle"))
    localization_size: int = field(default=32, metadata=positive())
    comm: CommConfig = CommConfig()
    touch_radius: float = field(default=0.25, metadata=positive())
    down_seconds: float = field(default=8.0, metadata=positive())
    removal_seconds: float = field(default=referee.REMOVAL_SECONDS, metadata=positive())
    physics: str = field(default="scene_fast", metadata=one_of(*SCENE_SETTINGS))
    play: str = field(default="kick", metadata=one_of(*pl.PLAYS))

    @property
    def num_robots(self) -> int:
        return 2 * self.per_side

    @property
    def half_frames(self) -> int:
        return int(round(self.half_seconds / frame_period()))

    @property
    def down_frames(self) -> int:
        return int(round(self.down_seconds / frame_period()))

    @property
    def removal_frames(self) -> int:
        return int(round(self.removal_seconds / frame_period()))


def frame_period() -> float:
    """s per camera frame (also the communication cycle)."""
    return loop.MOTION_FRAMES * C.CONTROL_DT


@struct.dataclass
class RefState:
    """The referee's book: frame () int32 camera frames played; half () int32 0 or 1;
    score (2,) int32 team 0, team 1; last_touch () int32 the team that touched the ball
    last; outs () int32 balls out so far; down (R,) int32 frames each robot has been
    fallen in a row; removed (R,) int32 frames left of each robot's removal (0: in
    play); removals () int32 removals so far."""

    frame: jax.Array
    half: jax.Array
    score: jax.Array
    last_touch: jax.Array
    outs: jax.Array
    down: jax.Array
    removed: jax.Array
    removals: jax.Array

    @classmethod
    def kickoff(cls, num_robots: int) -> RefState:
        """The book before the first kick-off."""
        zero = jnp.int32(0)
        return cls(frame=zero, half=zero, score=jnp.zeros(2, jnp.int32), last_touch=zero,
                   outs=zero, down=jnp.zeros(num_robots, jnp.int32),
                   removed=jnp.zeros(num_robots, jnp.int32), removals=zero)


@struct.dataclass
class CommState:
    """links: LinkState (R,); channel: the delay line; pending: Message (R,) sent last
    frame with its (R, R) [sender, receiver] deliveries ``delivered``."""

    links: linklib.LinkState
    channel: chlib.ChannelState
    pending: object
    delivered: jax.Array


@struct.dataclass
class MatchParams:
    """What varies between matches: teams, StrategyParams with leading axis (2,);
    seeds (2,) uint32 per-team seeds; channel: ChannelParams; robot_off (R,) bool
    robots switched off (they stand and never send); radio_off (R,) bool robots that
    play but never send."""

    teams: pl.StrategyParams
    seeds: jax.Array
    channel: chlib.ChannelParams
    robot_off: jax.Array
    radio_off: jax.Array


@struct.dataclass
class MatchState:
    """One match: the closed loop's state (MJX data on the jitted path), the referee's
    book and the radio."""

    loop: loop.LoopState
    ref: RefState
    comm: CommState


@struct.dataclass
class Events:
    """What the referee decided after a frame: goal () int32 (+1 at +x, -1 at -x, 0);
    out () bool; restart () bool (kick-off after a goal or at half time: the ball to
    the centre spot); ball_to (2,) where an out ball goes; place (R,) bool robots to put
    standing at rest at ``place_pose`` (R, 3) (kick-off places, parking, re-entry)."""

    goal: jax.Array
    out: jax.Array
    restart: jax.Array
    ball_to: jax.Array
    place: jax.Array
    place_pose: jax.Array


def kickoff_poses(kicking_team: jax.Array, half: jax.Array, per_side: int) -> jax.Array:
    """(2 * per_side, 3) kick-off poses: players 0..per_side-1 of each team."""
    rows = np.r_[np.arange(per_side), 4 + np.arange(per_side)]
    return referee.kickoff_poses(kicking_team, half)[rows]


def judge(ref: RefState, ball_xy: jax.Array, poses: jax.Array, fallen: jax.Array,
          off: jax.Array, teams: jax.Array, cfg: PhysicsMatchConfig,
          field: fieldlib.Field = fieldlib.DEFAULT_FIELD) -> tuple[RefState, Events]:
    """The referee after one frame: ``ball_xy`` (2,) m, true robot ``poses`` (R, 3),
    ``fallen`` (R,) bool robots lying down, ``off`` (R,) bool robots switched off,
    ``teams`` (R,) int32. Returns the new book and what to do to the physics state."""
    active = ~off & (ref.removed == 0)
    dist = jnp.where(active, jnp.linalg.norm(poses[:, :2] - ball_xy, axis=1), jnp.inf)
    nearest = jnp.argmin(dist)
    last_touch = jnp.where(dist[nearest] < cfg.touch_radius, teams[nearest], ref.last_touch)
    goal = referee.goal_scored(ball_xy, field)
    score, scorer = referee.award_goal(goal, ref.score, ref.half)
    out = referee.ball_out(ball_xy, field)
    ball_to = referee.replacement_point(ball_xy, referee.attack_sign(last_touch, ref.half),
                                        field)
    frame = ref.frame + 1
    half_time = frame == cfg.half_frames
    half = jnp.where(half_time, 1, ref.half)
    restart = (goal != 0) | half_time
    kicking = jnp.where(half_time, 1, 1 - scorer)
    # Removal: down too long or off the field; back after removal_frames.
    down = jnp.where(fallen & active, ref.down + 1, 0)
    remove = active & ((down > cfg.down_frames) | referee.left_field(poses, field))
    reenter = ref.removed == 1
    removed = jnp.where(remove, cfg.removal_frames, jnp.maximum(ref.removed - 1, 0))
    parked = referee.park_poses(cfg.num_robots)
    kickoff = jnp.where((removed > 0)[:, None], parked,
                        kickoff_poses(kicking, half, cfg.per_side))
    back = jnp.where(remove[:, None], parked,
                     referee.reentry_poses(teams, half, ball_xy, field))
    ref = RefState(frame=frame, half=half, score=score, last_touch=last_touch,
                   outs=ref.outs + out.astype(jnp.int32), down=jnp.where(remove, 0, down),
                   removed=removed, removals=ref.removals + jnp.sum(remove, dtype=jnp.int32))
    return ref, Events(goal=goal, out=out, restart=restart, ball_to=ball_to,
                       place=restart | remove | reenter,
                       place_pose=jnp.where(restart, kickoff, back))


def apply_events(scene, qpos: jax.Array, qvel: jax.Array, ev: Events):
    """(qpos (nq,), qvel (nv,)) after the referee's teleports: the ball on the centre
    spot on restart or at its replacement point when out, at rest; every placed robot
    standing at its place, at rest."""
    stand = jnp.asarray(scene.stand_qpos, qpos.dtype)
    moved = ev.restart | ev.out
    ball_xy = jnp.where(ev.restart, 0.0, ev.ball_to)
    qpos = qpos.at[0:3].set(jnp.where(moved, jnp.r_[ball_xy, stand[2]], qpos[0:3]))
    qvel = qvel.at[0:6].set(jnp.where(moved, 0.0, qvel[0:6]))
    for i in range(scene.num_robots):
        s, v = scene.robot_qpos(i), scene.robot_qvel(i)
        x, y, yaw = ev.place_pose[i]
        placed = stand[s].at[0:2].set(jnp.stack([x, y])).at[3:7].set(
            jnp.stack([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)]))
        qpos = qpos.at[s].set(jnp.where(ev.place[i], placed, qpos[s]))
        qvel = qvel.at[v].set(jnp.where(ev.place[i], 0.0, qvel[v]))
    return qpos, qvel


def torso_fallen(world: loop.LoopWorld, data) -> jax.Array:
    """(R,) bool: the body's z axis is tilted past the controller's fall threshold."""
    return jnp.stack([jnp.asarray(data.xmat[r.torso]).reshape(3, 3)[2, 2] < FALL_UP_Z
                      for r in world.robots])


class PhysicsMatch:
    """A physics match program for one config (static: close over it). See the module
    docstring; ``params``/``init``/``step`` are pure (vmap them over matches)."""

    def __init__(self, cfg: PhysicsMatchConfig, tsd: tsdlib.TeamStrategyDatabase | None = None):
        self.cfg = cfg
        player = pl.make_default_player(tsdlib.build_tsd() if tsd is None else tsd)
        agent = make_agent(player, load_default_tables(),
                           AgentConfig(localization=cfg.localization,
                                       localization_size=cfg.localization_size),
                           loc_params=loop.localization_params())
        self.world = loop.LoopWorld.create(
            build_scene(cfg.num_robots, SCENE_SETTINGS[cfg.physics]), agent,
                                           learned_controller())
        n, k = cfg.num_robots, cfg.per_side
        team = np.arange(n) // k
        self.team = team.astype(np.int32)
        self.player_index = (np.arange(n) % k).astype(np.int32)
        # Each robot's teammates; its own id fills the slots of absent players.
        self.mate_ids = np.array([[j for j in range(n) if team[j] == team[i] and j != i]
                                  + [i] * (4 - k) for i in range(n)], np.int32)
        self.probe_lead = probe_lead(cfg.comm)

    @property
    def player(self):
        return self.world.agent.player

    def params(self, team0: pl.StrategyParams, team1: pl.StrategyParams,
               seed: int = 0, robot_off=None, radio_off=None) -> MatchParams:
        """One match's params; ``robot_off``, ``radio_off``: (R,) bool (default none).
        Both teams play the config's ``play`` (their ``approach_kick`` is set from it)."""
        c = self.cfg.comm
        n = self.cfg.num_robots
        masks = {}
        for name, mask in (("robot_off", robot_off), ("radio_off", radio_off)):
            m = np.zeros(n, bool) if mask is None else np.asarray(mask, bool)
            if m.shape != (n,):
                raise ValueError(f"{name} must have shape ({n},), got {m.shape}")
            masks[name] = jnp.asarray(m)
        return MatchParams(
            teams=jax.tree.map(lambda a, b: jnp.stack([a, b]),
                               pl.with_play(team0, self.cfg.play),
                               pl.with_play(team1, self.cfg.play)),
            seeds=jnp.asarray([2 * seed, 2 * seed + 1], jnp.uint32),
            channel=chlib.channel_params(loss_prob=c.loss_prob,
                                         bit_error_rate=c.bit_error_rate,
                                         num_slots=c.num_slots, latency=c.latency),
            **masks)

    def strategies(self, params: MatchParams):
        """Every robot's strategy params, leading axis (R,)."""
        return jax.tree.map(lambda x: x[self.team], params.teams)

    def first_kickoff_poses(self) -> np.ndarray:
        """(R, 3) every robot's place at the first kick-off (team 0 kicks off)."""
        with jax.ensure_compile_time_eval():
            return np.asarray(kickoff_poses(jnp.int32(0), jnp.int32(0), self.cfg.per_side))

    def kickoff_qpos(self) -> np.ndarray:
        """(nq,) the first kick-off, everybody standing."""
        return self.world.scene.place(self.first_kickoff_poses(), np.zeros(2))

    def init_ref_comm(self, params: MatchParams, agents) -> tuple[RefState, CommState]:
        n = self.cfg.num_robots
        ref = RefState.kickoff(n)
        game = self.game(ref, params)
        idle = jax.vmap(lambda _: abstract._idle_command())(jnp.arange(n))
        msgs = jax.vmap(self.player.tell)(agents.belief, idle, game)
        comm = CommState(links=jax.vmap(lambda _: linklib.init_links())(jnp.arange(n)),
                         channel=chlib.init_channel(params.channel, msgs), pending=msgs,
                         delivered=jnp.zeros((n, n), bool))
        return ref, comm

    def init(self, key: jax.Array, params: MatchParams) -> MatchState:
        """MJX path: the first kick-off; the robots placed for it know where they stand
        (their localization starts there)."""
        state = loop.init_state(self.world, key, self.kickoff_qpos(), self.strategies(params),
                                jnp.asarray(self.first_kickoff_poses()))
        ref, comm = self.init_ref_comm(params, state.agents)
        return MatchState(loop=state, ref=ref, comm=comm)

    def game(self, ref: RefState, params: MatchParams) -> GameInfo:
        """Every robot's GameInfo (leading axis R)."""
        team = jnp.asarray(self.team)
        n = self.cfg.num_robots
        return GameInfo(time=jnp.full(n, ref.frame.astype(jnp.float32) * frame_period()),
                        own_score=ref.score[team], opp_score=ref.score[1 - team],
                        attack_sign=referee.attack_sign(team, ref.half),
                        player_index=jnp.asarray(self.player_index), seed=params.seeds[team])

    def tick(self, state: loop.LoopState, ref: RefState, comm: CommState,
             params: MatchParams) -> tuple[loop.LoopState, CommState, loop.StepInfo]:
        """Every robot hears last frame's messages, senses, decides and broadcasts (no
        physics). Robots switched off or removed hear nothing, stand (idle command) and
        stay silent, as do radios that failed. Returns the robots' state, the radio and
        what the frame showed."""
        n = self.cfg.num_robots
        k_next, k_sense = jax.random.split(state.key)
        on = self.robots_on(ref, params)
        heard = self.hear(comm, on)
        game = self.game(ref, params)
        sensors, frames = loop._sense(self.world, state, k_sense, loop.empty_inbox())
        sensors = sensors.replace(inbox=heard.inbox)
        agents, command = jax.vmap(self.world.agent.step)(state.agents, sensors, game)
        idle = jax.vmap(lambda _: abstract._idle_command())(jnp.arange(n))
        command = jax.tree.map(lambda c_, i: jnp.where(on, c_, i), command, idle)
        comm = self.broadcast(comm, heard, agents.belief, command, game, ref, params, on,
                              jax.random.fold_in(k_sense, 1))
        state = state.replace(agents=agents, command=command, key=k_next,
                              time=state.time + frame_period())
        return state, comm, loop.StepInfo(ball_visible=frames.truth.ball_visible,
                                          odometry=sensors.odometry)

    def robots_on(self, ref: RefState, params: MatchParams) -> jax.Array:
        """(R,) bool robots in play: neither switched off nor removed."""
        return ~params.robot_off & (ref.removed == 0)

    def hear(self, comm: CommState, on: jax.Array) -> abstract.Heard:
        """Last frame's messages arrive at the robots ``on`` (R,) bool."""
        c = self.cfg.comm
        return abstract.receive(comm.links, comm.pending, comm.delivered, self.mate_ids, on,
                                c.timer_threshold, self.probe_lead)

    def broadcast(self, comm: CommState, heard: abstract.Heard, belief, command, game,
                  ref: RefState, params: MatchParams, on: jax.Array, key: jax.Array
                  ) -> CommState:
        """The radio after every robot ``on`` with a working radio sends what it tells
        from its ``belief`` and ``command`` (leading axis R) on schedule."""
        n, c = self.cfg.num_robots, self.cfg.comm
        k_slot, k_err = jax.random.split(key)
        msg = jax.vmap(self.player.tell)(belief, command, game)
        channel, pending, delivered = abstract.send(
            comm.channel, params.channel, msg, ref.frame, c.send_period, heard,
            jax.random.uniform(k_slot, (n,)), jax.random.uniform(k_err, (n, n)),
            on & ~params.radio_off)
        return CommState(links=heard.links, channel=channel, pending=pending,
                         delivered=delivered)

    def judge(self, ref: RefState, state: loop.LoopState, params: MatchParams
              ) -> tuple[RefState, Events]:
        ball = loop.ball_position(self.world, state)[:2]
        return judge(ref, ball, loop.true_poses(self.world, state),
                     torso_fallen(self.world, state.data), params.robot_off,
                     jnp.asarray(self.team), self.cfg)

    def reset_placed(self, state: loop.LoopState, ev: Events) -> loop.LoopState:
        """Placed robots' motion controllers start over (no skill left running), their
        odometry stops (a teleport is no walk) and they know where they were put
        (``Agent.placed``)."""
        def where_placed(new, old):
            return jax.tree.map(
                lambda f, m: jnp.where(ev.place.reshape((-1,) + (1,) * (m.ndim - 1)), f, m),
                new, old)

        fresh = jax.vmap(lambda _: self.world.motion.init())(jnp.arange(self.cfg.num_robots))
        told = jax.vmap(self.world.agent.placed)(state.agents, ev.place_pose)
        return state.replace(motion=where_placed(fresh, state.motion),
                             agents=where_placed(told, state.agents),
                             velocity=jnp.where(ev.place[:, None], 0.0, state.velocity),
                             moved=jnp.where(ev.place[:, None], 0.0, state.moved))

    def step(self, ms: MatchState, params: MatchParams) -> MatchState:
        """MJX path: one camera frame of the whole match. Jittable, vmappable."""
        state, comm, _ = self.tick(ms.loop, ms.ref, ms.comm, params)
        state = loop.advance(self.world, state)
        state, ref = self.officiate(ms.ref, state, params)
        return MatchState(loop=state, ref=ref, comm=comm)

    def officiate(self, ref: RefState, state: loop.LoopState, params: MatchParams
                  ) -> tuple[loop.LoopState, RefState]:
        """MJX path: the referee after a frame's physics: the state after its teleports
        (kinematics refreshed, placed robots reset) and its new book."""
        ref, ev = self.judge(ref, state, params)
        qpos, qvel = apply_events(self.world.scene, state.data.qpos, state.data.qvel, ev)
        data = loop.refresh_kinematics(self.world, state.data.replace(qpos=qpos, qvel=qvel))
        return self.reset_placed(state.replace(data=data), ev), ref

    def run_batch(self, ms: MatchState, params: MatchParams, frames, every: int = 0
                  ) -> tuple[MatchState, dict | None]:
        """MJX path: ``frames`` camera frames of W matches ``ms``, ``params`` (leading axis
        W), the frame loop a ``lax.fori_loop`` (one copy of ``step`` in the program;
        without records ``frames`` may be traced, so one program serves any count).
        Returns (the final states, replay records of match 0 {field: (ceil(frames /
        every), ...)} after frames every, 2 every, ... and the last, as ``run_mujoco``
        records them, or None when ``every`` is 0). Jittable."""
        step = jax.vmap(self.step)
        if not every:
            return jax.lax.fori_loop(0, frames, lambda _, s: step(s, params), ms), None

        def chunk(ms, i):
            # The last chunk may be shorter: a traced trip count keeps one copy of step.
            ms = jax.lax.fori_loop(0, jnp.minimum(every, frames - i * every),
                                   lambda _, s: step(s, params), ms)
            first = jax.tree.map(lambda x: x[0], ms)
            return ms, snapshot(self, first.loop, first.ref, first.comm)

        return jax.lax.scan(chunk, ms, jnp.arange(-(-frames // every)))


def snapshot(match: PhysicsMatch, state: loop.LoopState, ref: RefState,
             comm: CommState) -> dict:
    """One replay record of a match (the fields of ``replay.FIELDS``)."""
    d, scene = state.data, match.world.scene
    joints = jnp.stack([d.qpos[scene.robot_qpos(i)][7:] for i in range(scene.num_robots)])
    est = jax.vmap(match.world.agent.pose_estimate)(state.agents)
    belief = state.agents.belief
    cmd = state.command
    return dict(
        time=ref.frame.astype(jnp.float32) * frame_period(), half=ref.half, score=ref.score,
        pose=loop.true_poses(match.world, state), joints=joints,
        ball=loop.ball_position(match.world, state), estimate=est,
        pose_reliability=belief.pose_reliability,
        ball_reliability=jax.vmap(wmlib.reliability)(belief)[:, wmlib.BALL],
        role=cmd.role, command=jnp.stack([cmd.direction, cmd.speed, cmd.turn], -1),
        kick=cmd.kick, leds=jax.vmap(linklib.status_leds)(comm.links), removed=ref.removed)


@functools.lru_cache(maxsize=4)
def _compiled(match: PhysicsMatch):
    """Jitted, match-batched pieces of the C MuJoCo path (compiled once per match)."""
    world = match.world
    # Robots placed where the match starts know where they stand.
    init = jax.jit(jax.vmap(lambda k, d, p: loop.init_robots(
        world, k, d, match.strategies(p), loop.data_poses(world, d))))
    init_rc = jax.jit(jax.vmap(match.init_ref_comm))
    tick = jax.jit(jax.vmap(match.tick))
    judge_ = jax.jit(jax.vmap(match.judge))
    apply = jax.jit(jax.vmap(functools.partial(apply_events, world.scene)))
    reset = jax.jit(jax.vmap(match.reset_placed))
    snap = jax.jit(jax.vmap(functools.partial(snapshot, match)))
    return init, init_rc, tick, judge_, apply, reset, snap, loop.MujocoPhysics(world)


def run_mujoco(match: PhysicsMatch, keys: jax.Array, params: MatchParams,
               qpos: np.ndarray | None = None, qvel: np.ndarray | None = None,
               frames: int | None = None, replay_every: int = 0, progress: bool = True,
               observe=None):
    """W matches through C MuJoCo (``closed_loop.MujocoPhysics``) from ``keys`` (W,) and
    ``params`` (leading axis W): the same frames as ``PhysicsMatch.step`` on MJX.
    Starts at the first kick-off, or from ``qpos`` (W, nq) / ``qvel`` (W, nv), the
    robots' localization where they stand; plays
    ``frames`` camera frames (default both halves). ``observe(state, ref)``, if given, is
    called with the robots' state (W, ...) and the referee's book after every frame, the
    referee's teleports done (for diagnostics; it changes nothing). Returns (the referee's books
    RefState (W,) as NumPy, replay records {field: (W, T, ...)} after frames
    ``replay_every``, 2 ``replay_every``, ... and the last, or None when 0)."""
    init, init_rc, tick, judge_, apply, reset, snap, physics = _compiled(match)
    w = len(keys)
    scene = match.world.scene
    nq, nv = scene.model.nq, scene.model.nv
    qpos = np.tile(match.kickoff_qpos(), (w, 1)) if qpos is None else np.asarray(qpos)
    qvel = np.zeros((w, nv)) if qvel is None else np.asarray(qvel)
    phys = physics.start(qpos, qvel)
    state = init(keys, physics.kinematics(phys), params)
    ref, comm = init_rc(params, state.agents)
    records = []
    total = 2 * match.cfg.half_frames if frames is None else frames
    for k in tqdm(range(total), desc=f"physics match {match.cfg.per_side}v"
                  f"{match.cfg.per_side}", unit="frame", disable=not progress):
        radio = []

        def robots(s, ref=ref, comm=comm, radio=radio):
            s, c, info = tick(s, ref, comm, params)
            radio.append(c)
            return s, info

        phys, state, _ = physics.frame(phys, state, robots)
        comm = radio[0]
        ref, ev = judge_(ref, state, params)
        if np.any(np.asarray(ev.restart) | np.asarray(ev.out)) or np.any(ev.place):
            # FULLPHYSICS layout: time, qpos, qvel, ...
            q, v = apply(phys[:, 1:1 + nq], phys[:, 1 + nq:1 + nq + nv], ev)
            phys = phys.copy()
            phys[:, 1:1 + nq], phys[:, 1 + nq:1 + nq + nv] = np.asarray(q), np.asarray(v)
            state = reset(state.replace(data=physics.kinematics(phys)), ev)
        if observe is not None:
            observe(state, ref)
        if replay_every and ((k + 1) % replay_every == 0 or k + 1 == total):
            records.append(jax.tree.map(np.asarray, snap(state, ref, comm)))
    ref = jax.tree.map(np.asarray, ref)
    if not replay_every:
        return ref, None
    return ref, {f: np.stack([r[f] for r in records], axis=1) for f in records[0]}


@functools.lru_cache(maxsize=4)
def mjx_program(match: PhysicsMatch, every: int):
    """Jitted ``(keys (W,), params (W,)) -> (RefState (W,), match 0's replay records or
    None)``: whole two-half matches on the MJX path, one program for every batch."""
    def play(keys, params):
        ms = jax.vmap(match.init)(keys, params)
        ms, rec = match.run_batch(ms, params, 2 * match.cfg.half_frames, every)
        return ms.ref, rec

    return jax.jit(play)


PATHS = ("mujoco", "mjx")
# The scene settings each path plays with: Newton for C MuJoCo (islands keep its
# factorizations small), conjugate gradients for MJX (one dense system per world).
PATH_SETTINGS = {"mujoco": "scene_fast", "mjx": "scene_cg"}


def play_batches(match: PhysicsMatch, params: MatchParams, key: jax.Array, batch_size: int,
                 progress: bool = True, replay_every: int = 0, path: str = "mujoco"):
    """Every match of ``params`` (leading axis M) in batches of ``batch_size`` (the last
    one padded, so one program serves all) on ``path``: "mujoco" (``run_mujoco``) or
    "mjx" (``mjx_program``). Match m plays with ``split(key, M)[m]`` whatever the batch.
    Returns (RefState with leading axis M as NumPy, the first match's replay records
    {field: (1, T, ...)} or None)."""
    if path not in PATHS:
        raise ValueError(f"path {path!r} unknown; use one of {PATHS}")
    m = jax.tree.leaves(params)[0].shape[0]
    keys = jax.random.split(key, m)
    books, first = [], None
    for start in tqdm(range(0, m, batch_size), desc="physics matches", unit="batch",
                      disable=not progress):
        idx = np.minimum(np.arange(start, start + batch_size), m - 1)
        batch = jax.tree.map(lambda x, i=idx: jnp.asarray(x[i]), params)
        if path == "mujoco":
            ref, rec = run_mujoco(match, keys[idx], batch, progress=False,
                                  replay_every=replay_every if start == 0 else 0)
            rec = None if rec is None else {k: v[:1] for k, v in rec.items()}
        else:
            # Every batch records its match 0 (one program); only the first one is kept.
            ref, rec = jax.tree.map(np.asarray, mjx_program(match, replay_every)(
                keys[idx], batch))
            rec = None if rec is None else {k: v[None] for k, v in rec.items()}
        first = rec if start == 0 else first
        keep = slice(0, min(batch_size, m - start))
        books.append(jax.tree.map(lambda x, k=keep: x[k], ref))
    return jax.tree.map(lambda *x: np.concatenate(x), *books), first
