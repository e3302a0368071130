"""Batched 4v4 match simulator, abstract mode (seed 9.2: up to eight robots, motion
noise, a communication subsystem with error rates, a judge).

One control tick (``dt`` = 0.1 s, 10 Hz) is also the decision tick and the
communication cycle. Per tick, for all eight robots at once:

1. communicate in (``_receive``): messages sent last tick arrive
   (``aibojax.comm.channel``); link tracking counts silences, sends EMERG_MSG probes
   and flags dead links (``aibojax.comm.link``);
2. sense (``_sense``): the camera sees what lies in its field of view (with noise) and
   the localization stand-in gives a pose; ``player.sense`` updates each world model;
3. decide (``_decide``): ``player.decide`` gives a command (robots inside a blocking
   skill keep executing it); communicate out (``_send``): ``player.tell`` composes the
   broadcast, sent on schedule (every ``send_period`` cycles, staggered), to answer a
   probe, or as a probe;
4. move (``_move``): robots walk within their speed limits (with the calibration, as the
   physics walk responds to the command, after its start-up lag) with motion noise;
   kicks and dribbling move the ball; ball (``_roll_ball``): the ball rolls and bounces
   (``aibojax.match.ball``), off the robots too;
5. referee (``_referee``): goals, an out ball's replacement, kick-offs and half time.

A whole match is one ``lax.scan`` over ``2 * half_duration / dt`` ticks with fixed-shape
state, so ``jax.vmap(play)`` runs thousands of matches as one program. Robots 0..3 are
team 0 (red), 4..7 team 1 (blue); robot 0 of each team starts as goalie.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.comm import channel as chlib
from aibojax.comm import link as linklib
from aibojax.comm.message import Inbox, Message
from aibojax.localization import standin as loclib
from aibojax.match import ball as balllib
from aibojax.match import calibration, referee
from aibojax.match import robots as rb
from aibojax.match.config import MatchConfig, probe_lead
from aibojax.strategy import behaviors as bh
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.types import BeliefInput, Command, GameInfo, Player

N = rb.NUM_ROBOTS
TEAM = np.arange(N) // 4
MATE_IDS = rb.OBJECT_ROBOT_IDS[:, :3]  # (8, 3) global ids of each robot's teammates
S = wmlib.NUM_SLOTS
# Shapes of a tick's uniform draws (detection, collision slot, packet error) and normal
# draws (range and bearing, motion, kick).
_U_PARTS = ((N, S), (N,), (N, N))
_G_PARTS = ((N, S, 2), (N, 5), (2,))
_U_SIZE = sum(int(np.prod(p)) for p in _U_PARTS)
_G_SIZE = sum(int(np.prod(p)) for p in _G_PARTS)


class TickNoise(NamedTuple):
    """A tick's random draws. Uniform in [0, 1): detect (8, S) per world-model slot,
    slot (8,) collision slot, error (8, 8) packet error; standard normal: polar (8, S, 2)
    range and bearing, motion (8, 5), kick (2,) angle and speed."""

    detect: jax.Array
    slot: jax.Array
    error: jax.Array
    polar: jax.Array
    motion: jax.Array
    kick: jax.Array


def _split(flat: jax.Array, parts) -> list[jax.Array]:
    """Cut a flat draw into arrays of the given shapes."""
    out, start = [], 0
    for shape in parts:
        size = int(np.prod(shape))
        out.append(flat[start:start + size].reshape(shape))
        start += size
    return out


def draw_noise(uniform_key: jax.Array, normal_key: jax.Array) -> TickNoise:
    """All of a tick's noise in one uniform and one normal draw: few PRNG call sites keep
    the compiled program small."""
    u = jax.random.uniform(uniform_key, (_U_SIZE,))
    g = jax.random.normal(normal_key, (_G_SIZE,))
    return TickNoise(*_split(u, _U_PARTS), *_split(g, _G_PARTS))


class Heard(NamedTuple):
    """Phase 1's result: links (LinkState, axis (8,)), each robot's ``Inbox``, and (8,)
    bool ``answer`` (a teammate's probe to answer) and ``probing`` (send a probe)."""

    links: linklib.LinkState
    inbox: Inbox
    answer: jax.Array
    probing: jax.Array


def receive(links: linklib.LinkState, pending: Message, pending_delivered: jax.Array,
            mate_ids: np.ndarray, on: jax.Array, timer_threshold: int, probe_lead: int
            ) -> Heard:
    """Messages sent last cycle arrive at N robots: ``links`` (N,) link states,
    ``pending`` (N,) messages with their (N, N) [sender, receiver] deliveries,
    ``mate_ids`` (N, 3) each robot's teammates (a robot's own id marks an empty slot:
    nothing is ever delivered to oneself, so that link goes dead), ``on`` (N,) bool.
    Link tracking counts silences, asks for EMERG_MSG probes and flags dead links."""
    inbox_msgs = jax.tree.map(lambda x: x[mate_ids], pending)
    n = on.shape[0]
    received = pending_delivered[mate_ids, jnp.arange(n)[:, None]] & on[:, None]
    links, send_probe = jax.vmap(linklib.link_update, in_axes=(0, 0, None, None))(
        links, received, timer_threshold, probe_lead)
    return Heard(links=links, inbox=Inbox(inbox_msgs, received, links.dead),
                 answer=jnp.any(received & inbox_msgs.emerg, axis=1),
                 probing=jnp.any(send_probe, axis=1))


def send(channel: chlib.ChannelState, params: chlib.ChannelParams, msg: Message,
         cycle: jax.Array, send_period: int, heard: Heard, slot_u: jax.Array,
         error_u: jax.Array, on: jax.Array):
    """N robots' broadcasts ``msg`` (N,) go out on schedule (every ``send_period``
    cycles, staggered by robot), to answer a probe, or as a probe; ``slot_u`` (N,) and
    ``error_u`` (N, N) uniform draws. Returns (channel state, messages arriving next
    cycle, their (N, N) deliveries)."""
    n = on.shape[0]
    msg = msg.replace(emerg=heard.probing)
    scheduled = (cycle % send_period) == (jnp.arange(n) % send_period)
    sending = (scheduled | heard.answer | heard.probing) & on
    channel, (pending, delivered) = chlib.channel_step(
        channel, params, msg, chlib.deliveries(slot_u, error_u, params, sending))
    return channel, pending, delivered


class Moved(NamedTuple):
    """Phase 4's result before the ball rolls: poses (8, 3), v_field (8, 2) m/s, walked
    (8, 3) robot-frame velocity at the tick's end (m/s, rad/s), busy (8,) s, skill (8,)
    int32, pan (8,) rad; the ball (xy, vel (2,)) after a kick or a
    dribble; kicked, held () bool with the robot doing it (kicker, holder () int32)."""

    poses: jax.Array
    v_field: jax.Array
    walked: jax.Array
    busy: jax.Array
    skill: jax.Array
    pan: jax.Array
    ball_xy: jax.Array
    ball_vel: jax.Array
    kicked: jax.Array
    kicker: jax.Array
    held: jax.Array
    holder: jax.Array


@struct.dataclass
class MatchParams:
    """What varies between matches of one batch (vmap axis 0).

    teams: StrategyParams with leading axis (2,), team 0 then team 1.
    seeds: (2,) uint32 per-team random seeds (random strategies).
    robot_off: (8,) bool robots switched off (they neither move nor send nor see).
    channel: ChannelParams of the wireless channel (loss, bit errors, collision slots).
    """

    teams: pl.StrategyParams
    seeds: jax.Array
    robot_off: jax.Array
    channel: chlib.ChannelParams


@struct.dataclass
class MatchStats:
    """Counters over a match, per team where shaped (2,): score, possession_ticks,
    kicks; outs () int32; dead_link_ticks () int32, robot-ticks with any link flagged
    dead."""

    score: jax.Array
    possession_ticks: jax.Array
    kicks: jax.Array
    outs: jax.Array
    dead_link_ticks: jax.Array


@struct.dataclass
class MatchState:
    """Full simulator state of one match (unbatched)."""

    tick: jax.Array  # () int32
    half: jax.Array  # () int32, 0 or 1
    poses: jax.Array  # (8, 3) true poses
    walked: jax.Array  # (8, 3) robot-frame velocity (m/s, rad/s) the walk has reached
    busy: jax.Array  # (8,) s left of the running blocking skill
    skill: jax.Array  # (8,) int32 the running skill (index into KICKS) or NO_KICK
    pan: jax.Array  # (8,) head pan, rad
    ball_xy: jax.Array  # (2,)
    ball_vel: jax.Array  # (2,)
    last_touch: jax.Array  # () int32 team that touched the ball last
    wm: wmlib.WorldModel  # leading axis (8,)
    loc: loclib.StandInState  # leading axis (8,)
    links: linklib.LinkState  # leading axis (8,)
    channel: chlib.ChannelState
    pending: Message  # (8,) messages arriving next tick
    pending_delivered: jax.Array  # (8, 8) [sender, receiver]
    stats: MatchStats
    key: jax.Array


@struct.dataclass
class Snapshot:
    """Trace sample: ball_xy (2,), poses (8, 3), score (2,), leds (8, 3) bool."""

    ball_xy: jax.Array
    poses: jax.Array
    score: jax.Array
    leds: jax.Array


def default_player(cfg: MatchConfig, field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
                   tsd: tsdlib.TeamStrategyDatabase | None = None) -> Player:
    """The seed's player with the simulator's walk speed and ball friction."""
    return pl.make_default_player(
        tsdlib.build_tsd() if tsd is None else tsd, field,
        walk_speed=rb.walk_limits(cfg.robot)[0], ball_decel=cfg.ball.decel,
        forget_s=cfg.ball_forget)


def _stack(tree, n: int = N):
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n,) + jnp.shape(x)), tree)


class MatchSimulator:
    """A compiled-once match program for one config and player.

    ``init(key, params) -> MatchState``, ``step(state, params) -> state`` (one tick) and
    ``play(key, params) -> (MatchStats, Snapshot trace)`` are pure and unbatched; vmap
    them over matches. The trace has one snapshot every ``trace_every`` ticks (leading
    axis ticks // trace_every), or is ``None`` when ``trace_every`` is 0.
    """

    def __init__(self, cfg: MatchConfig, player: Player | None = None,
                 field: fieldlib.Field = fieldlib.DEFAULT_FIELD, trace_every: int = 0):
        # Kicks per skill: launch speed mean and sd (m/s), direction bias from the kick
        # table's angle and its sd (rad); from the calibration table when there is one.
        speed = np.asarray(bh.KICK_SPEED)
        self.kick_speed, self.kick_speed_sd = speed, speed * cfg.ball.kick_speed_noise
        self.kick_angle_bias = np.zeros_like(speed)
        self.kick_angle_sd = np.full_like(speed, cfg.ball.kick_angle_noise)
        self.walk_gain = None  # the walk's response to walking while turning
        if cfg.calibration is not None:
            table = calibration.load(calibration.resolve(cfg.calibration))
            cfg = calibration.apply(cfg, table)
            self.kick_speed, self.kick_speed_sd, angle, self.kick_angle_sd = (
                table.kick_arrays())
            self.kick_angle_bias = angle - np.asarray(bh.KICK_ANGLE)
            self.walk_gain = table.walk_gain
        self.cfg = cfg
        self.field = field
        self.player = default_player(cfg, field) if player is None else player
        self.half_ticks = int(round(cfg.half_duration / cfg.dt))
        self.num_ticks = 2 * self.half_ticks
        if trace_every and self.num_ticks % trace_every:
            raise ValueError(f"trace_every = {trace_every} must divide the match's "
                             f"{self.num_ticks} ticks")
        self.trace_every = trace_every
        self.limits = rb.walk_limits(cfg.robot)
        self.probe_lead = probe_lead(cfg.comm)

    def params(self, team0: pl.StrategyParams, team1: pl.StrategyParams, seed: int = 0,
               robot_off=None, **channel) -> MatchParams:
        """MatchParams for one match; ``channel`` overrides the config's ``loss_prob``,
        ``bit_error_rate`` or ``num_slots``. Both teams play the config's ``play`` (their
        ``approach_kick`` is set from it)."""
        c = self.cfg.comm
        ch = dict(loss_prob=c.loss_prob, bit_error_rate=c.bit_error_rate,
                  num_slots=c.num_slots)
        unknown = set(channel) - set(ch)
        if unknown:
            raise ValueError(f"unknown channel parameter {sorted(unknown)[0]!r}")
        ch.update(channel)
        teams = jax.tree.map(lambda a, b: jnp.stack([a, b]), pl.with_play(team0, self.cfg.play),
                             pl.with_play(team1, self.cfg.play))
        off = jnp.zeros(N, bool) if robot_off is None else jnp.asarray(robot_off, bool)
        if off.shape != (N,):
            raise ValueError(f"robot_off must have shape ({N},), got {off.shape}")
        return MatchParams(
            teams=teams, seeds=jnp.asarray([2 * seed, 2 * seed + 1], jnp.uint32),
            robot_off=off, channel=chlib.channel_params(**ch, latency=c.latency))

    # -- state -------------------------------------------------------------------------
    def init(self, key: jax.Array, params: MatchParams) -> MatchState:
        """Kick-off of the first half by team 0; empty world models, all links alive."""
        k_loc, k_run = jax.random.split(fast_key(key))
        poses = referee.kickoff_poses(jnp.int32(0), jnp.int32(0))
        lc = self.cfg.localization
        loc = jax.vmap(loclib.init, in_axes=(0, 0, None, None, None, None))(
            jax.random.split(k_loc, N), poses, lc.position_sigma, lc.angle_sigma,
            lc.correlation, lc.reliability)
        wm = _stack(self.player.init())
        msgs = _stack(self.player.tell(self.player.init(), _idle_command(),
                                       _game_info(jnp.int32(0), 0.0)))
        zeros2 = jnp.zeros(2, jnp.int32)
        return MatchState(
            tick=jnp.int32(0), half=jnp.int32(0), poses=poses, walked=jnp.zeros((N, 3)),
            busy=jnp.zeros(N),
            skill=jnp.full(N, bh.NO_KICK, jnp.int32),
            pan=jnp.zeros(N), ball_xy=jnp.zeros(2), ball_vel=jnp.zeros(2),
            last_touch=jnp.int32(0), wm=wm, loc=loc, links=_stack(linklib.init_links()),
            channel=chlib.init_channel(params.channel, msgs), pending=msgs,
            pending_delivered=jnp.zeros((N, N), bool),
            stats=MatchStats(score=zeros2, possession_ticks=zeros2, kicks=zeros2,
                             outs=jnp.int32(0), dead_link_ticks=jnp.int32(0)),
            key=k_run,
        )

    def step(self, state: MatchState, params: MatchParams) -> MatchState:
        """One control tick, in the phases of the module docstring."""
        keys = jax.random.split(state.key, 4)
        noise = draw_noise(keys[0], keys[1])
        on = ~params.robot_off
        heard = self._receive(state, on)
        wm, loc = self._sense(state, noise, keys[2], heard.inbox, on)
        cmd, game = self._decide(state, params, wm)
        channel, pending, delivered = self._send(state, params, wm, cmd, game, heard, noise,
                                                 on)
        moved = self._move(state, cmd, noise, on)
        ball_xy, ball_vel, last_touch = self._roll_ball(state, moved)
        state = state.replace(wm=wm, loc=loc, links=heard.links, channel=channel,
                              pending=pending, pending_delivered=delivered, key=keys[3])
        return self._referee(state, moved, ball_xy, ball_vel, last_touch, on)

    def _receive(self, state: MatchState, on: jax.Array) -> Heard:
        """Phase 1: messages sent last tick arrive; link tracking counts silences, asks
        for EMERG_MSG probes and flags dead links."""
        return receive(state.links, state.pending, state.pending_delivered, MATE_IDS, on,
                       self.cfg.comm.timer_threshold, self.probe_lead)

    def _sense(self, state: MatchState, noise: TickNoise, loc_key: jax.Array, inbox: Inbox,
               on: jax.Array) -> tuple[wmlib.WorldModel, loclib.StandInState]:
        """Phase 2: camera percepts and the localization stand-in's pose go into each
        world model with the inbox. Returns (world models, stand-in states), axis (8,)."""
        objects = rb.object_positions(state.poses, state.ball_xy, self.field)
        rel, seen, rel_r = jax.vmap(rb.camera_percepts, in_axes=(0, 0, 0, 0, 0, None, 0))(
            noise.detect, noise.polar, state.poses, state.pan, objects, self.cfg.perception,
            on)
        loc = jax.vmap(loclib.motion_update)(state.loc, jax.random.split(loc_key, N))
        loc = jax.vmap(loclib.sensor_update)(loc, state.poses)
        est_pose, est_r = jax.vmap(loclib.estimate)(loc)
        percepts = BeliefInput(time=jnp.full(N, self._time(state)), pose=est_pose,
                               pose_reliability=est_r, rel=rel, seen=seen, reliability=rel_r)
        return jax.vmap(self.player.sense)(state.wm, percepts, inbox), loc

    def _decide(self, state: MatchState, params: MatchParams, wm: wmlib.WorldModel
                ) -> tuple[Command, GameInfo]:
        """Phase 3: every robot's command (axis (8,)) from its world model and the game."""
        team = jnp.asarray(TEAM)
        score = state.stats.score
        game = GameInfo(time=jnp.full(N, self._time(state)), own_score=score[team],
                        opp_score=score[1 - team],
                        attack_sign=referee.attack_sign(team, state.half),
                        player_index=jnp.arange(N, dtype=jnp.int32) % 4,
                        seed=params.seeds[team])
        robot_params = jax.tree.map(lambda x: x[team], params.teams)
        return jax.vmap(self.player.decide)(robot_params, wm, game), game

    def _send(self, state: MatchState, params: MatchParams, wm: wmlib.WorldModel,
              cmd: Command, game: GameInfo, heard: Heard, noise: TickNoise, on: jax.Array):
        """Phase 3, messages out: the broadcast goes out on schedule (every
        ``send_period`` cycles, staggered), to answer a probe, or as a probe. Returns
        (channel state, messages arriving next tick, their (8, 8) deliveries)."""
        msg = jax.vmap(self.player.tell)(wm, cmd, game)
        return send(state.channel, params.channel, msg, state.tick, self.cfg.comm.send_period,
                    heard, noise.slot, noise.error, on)

    def _move(self, state: MatchState, cmd: Command, noise: TickNoise, on: jax.Array
              ) -> Moved:
        """Phase 4: robots walk within their speed limits with motion noise, start kicks
        (blocking skills) and pan their heads; a kick sends the ball off, a dribbler
        keeps it on its chin unless an opponent contests it."""
        cfg, field = self.cfg, self.field
        team = jnp.asarray(TEAM)
        free = (state.busy <= 0) & on
        in_chin = rb.ball_in_chin(state.poses, state.ball_xy)
        kicking = free & (cmd.kick >= 0)
        dribbling = free & cmd.owns_ball & in_chin & ~kicking
        v_body, omega = jax.vmap(rb.body_velocity, in_axes=(0, None, 0, None, None, None))(
            cmd, self.limits, dribbling, cfg.robot.dribble_factor, cfg.robot.shared_turn_budget,
            self.walk_gain)
        walking = free & ~kicking
        mean, walked = rb.start_up(state.walked, jnp.concatenate([v_body, omega[:, None]], 1),
                                   walking, cfg.dt, cfg.robot.startup_walk_s,
                                   cfg.robot.startup_turn_s)
        poses, v_field = rb.move_robots(noise.motion, state.poses, mean[:, :2], mean[:, 2],
                                        walking, cfg.dt, cfg.robot, field)
        kick_id = jnp.clip(cmd.kick, 0, len(bh.KICKS) - 1)
        busy = jnp.where(kicking, bh.KICK_DURATION[kick_id], jnp.maximum(state.busy - cfg.dt,
                                                                           0.0))
        pan = jnp.where(free, jnp.clip(cmd.head_pan, -bh.HEAD_PAN_LIMIT, bh.HEAD_PAN_LIMIT),
                        state.pan)
        ball_dist = jnp.linalg.norm(state.poses[:, :2] - state.ball_xy, axis=-1)
        in_reach = rb.ball_in_reach(state.poses, state.ball_xy, cmd.kick)
        kicked, kk = rb.first_true(kicking & in_reach & (cmd.kick != bh.BLOCK), ball_dist)
        held, hk = rb.first_true(dribbling, ball_dist)
        # Contest: an opponent at the ball takes it off the dribbler's chin.
        contested = jnp.any((team != team[hk]) & on & (ball_dist < rb.CONTEST_REACH))
        held = held & ~kicked & ~contested
        ball_xy, ball_vel = self._kick(noise.kick, state, poses, cmd, kicked, kk, kick_id,
                                       in_chin[kk])
        ball_xy = jnp.where(held, rb.chin_point(poses[hk]), ball_xy)
        ball_vel = jnp.where(held, v_field[hk], ball_vel)
        skill = jnp.where(kicking, kick_id, jnp.where(busy > 0, state.skill, bh.NO_KICK))
        return Moved(poses=poses, v_field=v_field, walked=walked, busy=busy, skill=skill, pan=pan,
                     ball_xy=ball_xy, ball_vel=ball_vel, kicked=kicked, kicker=kk, held=held,
                     holder=hk)

    def _roll_ball(self, state: MatchState, moved: Moved
                   ) -> tuple[jax.Array, jax.Array, jax.Array]:
        """Phase 4, the ball: it rolls and bounces in substeps, and off the robots' bodies
        in each one (a 3 m/s shot moves 0.3 m a tick, more than a body is wide). Returns
        (ball_xy (2,), ball_vel (2,), team that touched it last ())."""
        bc, field, team = self.cfg.ball, self.field, jnp.asarray(TEAM)
        ball_xy, ball_vel, held = moved.ball_xy, moved.ball_vel, moved.held
        span = jnp.where(moved.skill == bh.BLOCK, rb.BLOCK_HALF_SPAN, 0.0)
        toucher = jnp.int32(-1)
        h = self.cfg.dt / bc.substeps
        for _ in range(bc.substeps):
            ball_xy, ball_vel = balllib.ball_step(ball_xy, ball_vel, h, field, bc.decel,
                                                  bc.restitution, bc.post_radius, 1)
            pushed_xy, pushed_vel, touch = rb.push_ball(
                ball_xy, ball_vel, moved.poses, moved.v_field, field.ball_radius,
                bc.robot_restitution, span)
            ball_xy = jnp.where(held, ball_xy, pushed_xy)
            ball_vel = jnp.where(held, ball_vel, pushed_vel)
            toucher = jnp.where(touch >= 0, touch, toucher)
        last_touch = jnp.select([moved.kicked, held, toucher >= 0],
                                [team[moved.kicker], team[moved.holder],
                                 team[jnp.maximum(toucher, 0)]], state.last_touch)
        return ball_xy, ball_vel, last_touch

    def _referee(self, state: MatchState, moved: Moved, ball_xy: jax.Array,
                 ball_vel: jax.Array, last_touch: jax.Array, on: jax.Array) -> MatchState:
        """Phase 5: the referee counts goals, replaces an out ball and handles kick-offs
        and half time; the tick's counters go into the stats. ``state`` carries this
        tick's world models, links and channel already."""
        field, team = self.field, jnp.asarray(TEAM)
        score = state.stats.score
        goal = referee.goal_scored(ball_xy, field)
        new_score, scorer = referee.award_goal(goal, score, state.half)
        out = referee.ball_out(ball_xy, field)
        ball_xy = jnp.where(out, referee.replacement_point(
            ball_xy, referee.attack_sign(last_touch, state.half), field), ball_xy)
        ball_vel = jnp.where(out, 0.0, ball_vel)
        tick = state.tick + 1
        half_time = tick == self.half_ticks
        half = jnp.where(half_time, 1, state.half)
        restart = (goal != 0) | half_time
        kickoff_team = jnp.where(half_time, 1, 1 - scorer)
        poses = jnp.where(restart, referee.kickoff_poses(kickoff_team, half), moved.poses)
        ball_xy = jnp.where(restart, 0.0, ball_xy)
        ball_vel = jnp.where(restart, 0.0, ball_vel)
        busy = jnp.where(restart, 0.0, moved.busy)
        walked = jnp.where(restart, 0.0, moved.walked)
        skill = jnp.where(restart, bh.NO_KICK, moved.skill)

        s = state.stats
        holder_team = jax.nn.one_hot(team[moved.holder], 2, dtype=jnp.int32) * moved.held
        stats = MatchStats(
            score=new_score, possession_ticks=s.possession_ticks + holder_team,
            kicks=s.kicks + jax.nn.one_hot(team[moved.kicker], 2,
                                           dtype=jnp.int32) * moved.kicked,
            outs=s.outs + out.astype(jnp.int32),
            dead_link_ticks=s.dead_link_ticks + jnp.sum(jnp.any(state.links.dead, axis=1)
                                                        & on),
        )
        return state.replace(tick=tick, half=half, poses=poses, walked=walked, busy=busy,
                             skill=skill,
                             pan=moved.pan, ball_xy=ball_xy, ball_vel=ball_vel,
                             last_touch=last_touch, stats=stats)

    def _time(self, state: MatchState) -> jax.Array:
        """() float32 s since the first kick-off."""
        return state.tick.astype(jnp.float32) * self.cfg.dt

    def kick_velocity(self, noise: jax.Array, heading: jax.Array, kick: jax.Array,
                      kick_angle: jax.Array) -> jax.Array:
        """(2,) m/s field-frame ball velocity of kick ``kick`` () int32 commanded at
        ``kick_angle`` () rad by a robot facing ``heading`` () rad; ``noise`` (2,)
        standard normal draws for its angle and speed. The calibrated direction bias is
        mirrored with the commanded angle (the head kick goes either way)."""
        mirror = jnp.where(kick_angle * bh.KICK_ANGLE[kick] < 0, -1.0, 1.0)
        angle = (heading + kick_angle + mirror * jnp.asarray(self.kick_angle_bias)[kick]
                 + jnp.asarray(self.kick_angle_sd)[kick] * noise[0])
        speed = (jnp.asarray(self.kick_speed)[kick]
                 + jnp.asarray(self.kick_speed_sd)[kick] * noise[1])
        return jnp.maximum(speed, 0.0) * jnp.stack([jnp.cos(angle), jnp.sin(angle)])

    def _kick(self, noise, state: MatchState, poses, cmd: Command, kicked, kk, kick_id,
              from_chin):
        """Ball (xy, vel) after the kick of robot ``kk`` (when ``kicked``), from its chin
        when ``from_chin`` (a held ball), else from where the ball lies (a kick's spot);
        ``noise`` (2,) standard normal draws perturb the kick's angle and speed."""
        vel = self.kick_velocity(noise, poses[kk, 2], kick_id[kk], cmd.kick_angle[kk])
        start = jnp.where(from_chin, rb.chin_point(poses[kk]), state.ball_xy)
        return (jnp.where(kicked, start, state.ball_xy),
                jnp.where(kicked, vel, state.ball_vel))

    # -- whole match -------------------------------------------------------------------
    def snapshot(self, state: MatchState) -> Snapshot:
        return Snapshot(ball_xy=state.ball_xy, poses=state.poses, score=state.stats.score,
                        leds=jax.vmap(linklib.status_leds)(state.links))

    def run(self, state: MatchState, params: MatchParams, num_ticks: int):
        """Advance ``num_ticks`` ticks; returns (state, trace or None)."""
        def tick(s, _):
            return self.step(s, params), None

        if not self.trace_every:
            return jax.lax.scan(tick, state, length=num_ticks)[0], None

        def chunk(s, _):
            s = jax.lax.scan(tick, s, length=self.trace_every)[0]
            return s, self.snapshot(s)

        return jax.lax.scan(chunk, state, length=num_ticks // self.trace_every)

    def play(self, key: jax.Array, params: MatchParams) -> tuple[MatchStats, Snapshot | None]:
        """A full two-half match from kick-off: (final stats, trace)."""
        state, trace = self.run(self.init(key, params), params, self.num_ticks)
        return state.stats, trace


def fast_key(key: jax.Array) -> jax.Array:
    """A key of the ``unsafe_rbg`` generator derived from any key. The match draws many
    small random arrays each tick; with RngBitGenerator they compile about three times
    faster and run faster than with threefry (measured on CPU). Deterministic for a given
    key, program and backend."""
    return jax.random.wrap_key_data(jax.random.bits(key, (4,), jnp.uint32), impl="unsafe_rbg")


def _idle_command() -> Command:
    f = jnp.float32(0.0)
    return Command(direction=f, speed=f, turn=f, owns_ball=jnp.asarray(False), head_pan=f,
                      kick=jnp.int32(bh.NO_KICK), kick_angle=f, role=jnp.int32(0),
                      looking=jnp.asarray(False))


def _game_info(player_index, time: float) -> GameInfo:
    return GameInfo(time=jnp.float32(time), own_score=jnp.int32(0), opp_score=jnp.int32(0),
                       attack_sign=jnp.float32(1.0), player_index=jnp.int32(player_index),
                       seed=jnp.uint32(0))
