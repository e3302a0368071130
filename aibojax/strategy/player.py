"""The report's AbstractPlayer (Figure 2-2) as pure functions.

A player is a ``Player`` of three functions:

- ``sense(world_model, percepts, inbox) -> world_model``, called every cycle with what the
  robot saw and heard;
- ``decide(params, world_model, game) -> Command``, the decision making, called every
  decision tick while no blocking skill runs;
- ``tell(world_model, command, game) -> Message``, what the robot broadcasts.

``params`` is the strategy's own pytree (for the default player a ``StrategyParams``), so
strategies that differ only in parameters share one compiled match and vmap. A user's
strategy plugs in by supplying another ``Player`` (and params pytree) to
``aibojax.match.abstract``.

The default player is the report's: the overall team strategy from the fuzzy rules through
the Team Strategy Database, roles and formation slots from the TSD, the closest player
grabbing the ball toward its predicted position, looking when the ball is unreliable
(unless holding it), and shot selection by position.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
from flax import struct

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.comm.message import Message
from aibojax.strategy import behaviors as bh
from aibojax.strategy import tsd as tsdlib
from aibojax.types import Command, GameInfo, Player

FUZZY_TSD, FIXED_LEVEL, RANDOM_LEVEL = 0, 1, 2
MODE_NAMES = ("fuzzy_tsd", "fixed_level", "random_level")


@struct.dataclass
class StrategyParams:
    """Parameters of the default player (scalars, so a batch of strategies vmaps).

    mode: () int32, where the attack level comes from: ``FUZZY_TSD``, ``FIXED_LEVEL``
    (``fixed_attack``) or ``RANDOM_LEVEL`` (uniform, redrawn every ``random_hold_s``).
    fixed_attack: () float32 in [0, 1]. opponent_strength: () float32 in [0, 1], the
    fuzzy input. shoot_range: () float32 m, distance to the goal within which a holder
    shoots (0: it never kicks and dribbles into the goal). random_hold_s: () float32 s.
    dribble_speed: () float32 in [0, 1], the holder's walk speed fraction;
    dribble_turn: () float32, its turn fraction per radian of the goal's bearing.
    approach_kick: () bool, the robot going for the ball never grabs it: it walks behind
    the ball and kicks it at the goal from a standing approach
    (``behaviors.approach_kick``), the play of a robot whose walk with the ball under
    the chin is too slow.
    """

    mode: jax.Array
    fixed_attack: jax.Array
    opponent_strength: jax.Array
    shoot_range: jax.Array
    random_hold_s: jax.Array
    dribble_speed: jax.Array
    dribble_turn: jax.Array
    approach_kick: jax.Array


def strategy_params(mode: int = FUZZY_TSD, fixed_attack: float = 0.5,
                    opponent_strength: float = 0.5, shoot_range: float = 1.8,
                    random_hold_s: float = 10.0, dribble_speed: float = 0.7,
                    dribble_turn: float = 2.0, approach_kick: bool = False) -> StrategyParams:
    return StrategyParams(
        mode=jnp.int32(mode), fixed_attack=jnp.float32(fixed_attack),
        opponent_strength=jnp.float32(opponent_strength),
        shoot_range=jnp.float32(shoot_range), random_hold_s=jnp.float32(random_hold_s),
        dribble_speed=jnp.float32(dribble_speed), dribble_turn=jnp.float32(dribble_turn),
        approach_kick=jnp.bool_(approach_kick),
    )


def named_strategy(name: str) -> StrategyParams:
    """The evaluated strategies: ``fuzzy_tsd`` (the report's), ``all_attack`` and
    ``all_defence`` (fixed attack level 1 or 0) and ``random`` (a random level held for
    10 s)."""
    table = {
        "fuzzy_tsd": strategy_params(FUZZY_TSD),
        "all_attack": strategy_params(FIXED_LEVEL, fixed_attack=1.0),
        "all_defence": strategy_params(FIXED_LEVEL, fixed_attack=0.0),
        "random": strategy_params(RANDOM_LEVEL),
    }
    if name not in table:
        raise ValueError(f"strategy {name!r}: must be one of {sorted(table)}")
    return table[name]


# The plays of the robot going for the ball (``StrategyParams.approach_kick``): "kick"
# walks behind the ball and kicks it at the goal from the kick's spot; "dribble" takes it
# under the chin and walks it in (shooting within ``shoot_range``).
PLAYS = ("kick", "dribble")


def with_play(params: StrategyParams, play: str) -> StrategyParams:
    """``params`` playing ``play`` (one of ``PLAYS``): what the robots' motion can do
    decides it (in physics the walk with the ball under the chin is too slow to dribble),
    so the match engines set it from their config for every strategy."""
    if play not in PLAYS:
        raise ValueError(f"play {play!r}: must be one of {list(PLAYS)}")
    return params.replace(approach_kick=jnp.full_like(params.approach_kick, play == "kick"))


def hash_uniform(seed: jax.Array, counter: jax.Array) -> jax.Array:
    """A uniform [0, 1) number from two uint32 words through an integer mixing hash
    (Wellons' "lowbias32", two rounds): every robot of a team draws the same level
    without a PRNG key in the world model, and without a PRNG call in the decision."""
    x = seed.astype(jnp.uint32) * jnp.uint32(0x9E3779B9) ^ counter.astype(jnp.uint32)
    for _ in range(2):
        x = x ^ (x >> 16)
        x = x * jnp.uint32(0x7FEB352D)
        x = x ^ (x >> 15)
        x = x * jnp.uint32(0x846CA68B)
        x = x ^ (x >> 16)
    return (x >> 8).astype(jnp.float32) / jnp.float32(1 << 24)


def attack_level(params: StrategyParams, tsd: tsdlib.TeamStrategyDatabase,
                 game: GameInfo) -> jax.Array:
    """() float32 attack level from the strategy's source (no fuzzy computation)."""
    diff = (game.own_score - game.opp_score).astype(jnp.float32)
    fuzzy_level, _ = tsdlib.lookup(tsd, diff, game.time / 60.0, params.opponent_strength)
    bucket = jnp.floor(game.time / params.random_hold_s).astype(jnp.uint32)
    random_level = hash_uniform(game.seed, bucket)
    return jnp.select([params.mode == FUZZY_TSD, params.mode == FIXED_LEVEL],
                      [fuzzy_level, params.fixed_attack], random_level)


class Situation(NamedTuple):
    """What one robot's decision starts from (scalars unless shaped), from its world model.

    sign: () +1 when attacking +x. ball_ok: () bool, the ball is reliable. ball_xy,
    ball_vel: (2,) field frame; ball_team: (2,) team frame; ball_rel: (2,) robot frame;
    ball_dist () m, ball_bearing () rad. holding: () bool, the ball is under the chin.
    goal_xy: (2,) field-frame centre of the opponent goal; goal_rel (2,), goal_dist () m,
    goal_bearing () rad in the robot frame.
    """

    sign: jax.Array
    ball_ok: jax.Array
    ball_xy: jax.Array
    ball_vel: jax.Array
    ball_team: jax.Array
    ball_rel: jax.Array
    ball_dist: jax.Array
    ball_bearing: jax.Array
    holding: jax.Array
    goal_xy: jax.Array
    goal_rel: jax.Array
    goal_dist: jax.Array
    goal_bearing: jax.Array


def situation(wm: wmlib.WorldModel, game: GameInfo, half_length: float) -> Situation:
    s = game.attack_sign
    ball_ok = wmlib.reliability(wm)[wmlib.BALL] > 0
    ball_xy, ball_rel = wm.abs[wmlib.BALL], wm.rel[wmlib.BALL]
    goal_xy = jnp.stack([s * half_length, 0.0])
    goal_rel = wmlib.to_robot(wm.pose, goal_xy)
    return Situation(
        sign=s, ball_ok=ball_ok, ball_xy=ball_xy, ball_vel=wm.vel[wmlib.BALL],
        ball_team=s * ball_xy, ball_rel=ball_rel, ball_dist=jnp.linalg.norm(ball_rel),
        ball_bearing=jnp.arctan2(ball_rel[1], ball_rel[0]),
        holding=bh.holds_ball(ball_rel, ball_ok), goal_xy=goal_xy, goal_rel=goal_rel,
        goal_dist=jnp.linalg.norm(goal_rel), goal_bearing=jnp.arctan2(goal_rel[1], goal_rel[0]))


def formation_targets(tsd: tsdlib.TeamStrategyDatabase, level: jax.Array, sit: Situation,
                      half_length: float, goal_width: float) -> jax.Array:
    """(4, 2) field-frame slot targets: the TSD formation of ``level`` about the ball,
    the goalie on its arc, and defenders marking the ball-side lane (on the goal-ball
    line, spread across it by their formation's y)."""
    s, ball_team = sit.sign, sit.ball_team
    targets = s * tsdlib.formation_targets(tsd, level, ball_team)
    targets = targets.at[0].set(s * bh.goalie_target(ball_team, half_length, goal_width))
    base_y = tsd.formations[level, :, 1]
    lanes = bh.lane_target(ball_team, half_length, jnp.clip(base_y, -0.3, 0.3)[:, None])
    is_def = (tsd.slot_roles[level] == tsdlib.DEFENDER) & (jnp.arange(4) > 0)
    return jnp.where(is_def[:, None], s * lanes, targets)


def goes_for_ball(sit: Situation, team: tuple, slots: jax.Array, is_goalie: jax.Array,
                  i: jax.Array, field: fieldlib.Field) -> jax.Array:
    """() bool: this robot (team index ``i``) grabs the ball. ``team`` is
    ``behaviors.team_positions``' (positions, alive, known, holding)."""
    positions, alive, known, mates_holding = team
    everyone_holding = mates_holding.at[i].set(sit.holding)
    in_area = bh.in_own_penalty_area(sit.ball_team, field)
    # Teammates whose position is unknown cannot claim the ball.
    i_grab = sit.ball_ok & (bh.grabber(positions, alive & known, slots, sit.ball_xy, in_area,
                                       everyone_holding) == i)
    # Field players next to a loose ball contest it.
    return i_grab | (sit.ball_ok & ~is_goalie & (sit.ball_dist < bh.CONTEST_RANGE)
                     & ~jnp.any(mates_holding))


def shot_or_block(sit: Situation, is_goalie: jax.Array, shoot_range: jax.Array,
                  half_length: float, goal_width: float) -> tuple[jax.Array, jax.Array]:
    """(kick () int32 or ``NO_KICK``, kick angle () rad). A holder shoots within
    ``shoot_range`` of the goal (the goalie clears a ball it holds at once); the goalie
    blocks a ball rolling at its goal once it is close."""
    shoot = sit.holding & ((sit.goal_dist < shoot_range) | is_goalie)
    kick, kick_angle = bh.select_shot(sit.goal_bearing, sit.goal_dist)
    block = (is_goalie & sit.ball_ok & ~sit.holding & (sit.ball_dist < bh.BLOCK_RANGE)
             & bh.ball_coming_at_goal(sit.ball_team, sit.sign * sit.ball_vel, half_length,
                                      goal_width))
    return jnp.where(shoot, kick, jnp.where(block, bh.BLOCK, bh.NO_KICK)), kick_angle


def walk_choice(sit: Situation, wm: wmlib.WorldModel, i_grab: jax.Array, looking: jax.Array,
                slot_target: jax.Array, walk_speed: float, ball_decel: float,
                params: StrategyParams, goal_depth: float, kick_walk: bh.Walk) -> bh.Walk:
    """The walk: a holder dribbles at ``params.dribble_speed`` toward the middle of the
    goal (``goal_depth`` m behind the goal line: walking in with the ball scores),
    turning with the ball at ``params.dribble_turn`` per radian; the grabber walks to the
    predicted meeting point (with ``params.approach_kick``, it walks ``kick_walk``, the
    approach to the kick spot); a robot that lost the ball turns in place looking;
    everyone else walks to its formation slot (field frame (2,)) facing the ball."""
    inside = wmlib.to_robot(wm.pose, sit.goal_xy + jnp.stack([sit.sign * goal_depth / 2, 0.0]))
    bearing = jnp.arctan2(inside[1], inside[0])
    dribble = bh.walk_to(inside, bearing, owns_ball=True, slow_radius=goal_depth)
    dribble = dribble._replace(speed=params.dribble_speed * dribble.speed,
                               turn=jnp.clip(params.dribble_turn * bearing, -1.0, 1.0))
    approach = bh.grab_approach(wm.pose[:2], sit.ball_xy, sit.ball_vel, sit.goal_xy,
                                walk_speed, ball_decel)
    grab = bh.walk_to(wmlib.to_robot(wm.pose, approach), sit.ball_bearing, slow_radius=0.15)
    grab = jax.tree.map(lambda k, g: jnp.where(params.approach_kick, k, g), kick_walk, grab)
    slot_walk = bh.walk_to(wmlib.to_robot(wm.pose, slot_target), sit.ball_bearing)
    look = bh.Walk(jnp.float32(0.0), jnp.float32(0.0), jnp.float32(0.6), jnp.asarray(False))
    choice = jnp.select([sit.holding, i_grab, looking], [0, 1, 2], 3)
    return bh.choose_walk([dribble, grab, look, slot_walk], choice)


def kick_approach(sit: Situation, wm: wmlib.WorldModel, ball_speed: jax.Array,
                  half_length: float, goal_width: float) -> tuple[bh.KickApproach, jax.Array]:
    """The approach-and-kick toward its aim, and whether the kicker should look up for
    the goal before it fires (() bool).

    The aim: a ball beside the goal (``behaviors.beside_goal``) goes to the set-up point
    in front of it (placed by the pose estimate); any other at the attacked goal's
    ``behaviors.shot_target`` (clear of the opponents it believes in the way), placed
    from the goal where the robot saw it within
    ``behaviors.GOAL_MEMORY_S`` (carried on the robot's motion), else where the pose
    estimate puts it. A kick at the goal from farther than ``behaviors.NEAR_GOAL``
    waits for a fresh sighting of it (the kicker looks up); every kick waits for a ball
    seen within ``behaviors.BALL_FRESH``.
    """
    beside = bh.beside_goal(sit.ball_team, half_length, goal_width)
    seen_rel, fresh = wmlib.seen_goal(wm, (sit.sign > 0).astype(jnp.int32), bh.GOAL_MEMORY_S)
    setup_rel = wmlib.to_robot(wm.pose, sit.sign * bh.setup_point(half_length))
    # The shot's target, placed from the goal's centre (seen, or where the pose puts it).
    keepers = sit.sign * wm.abs[wmlib.OPPONENTS]
    target = bh.shot_target(sit.ball_team, half_length, goal_width, keepers,
                            wmlib.usable(wm)[wmlib.OPPONENTS])
    offset = sit.sign * target - sit.goal_xy
    offset_rel = wmlib.to_robot(jnp.stack([0.0, 0.0, wm.pose[2]]), offset)
    aim = jnp.where(beside, setup_rel,
                    jnp.where(fresh, seen_rel, sit.goal_rel) + offset_rel)
    approach = bh.approach_kick(sit.ball_rel, aim, ball_speed)
    ready = approach.kick != bh.NO_KICK
    glance = ready & ~beside & ~fresh & (sit.goal_dist > bh.NEAR_GOAL)
    ball_fresh = wm.time - wm.last_update[wmlib.BALL] <= bh.BALL_FRESH
    fire = ready & ~glance & ball_fresh
    return approach._replace(kick=jnp.where(fire, approach.kick, bh.NO_KICK)), glance


def make_default_player(tsd: tsdlib.TeamStrategyDatabase,
                        field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
                        walk_speed: float = 0.3, ball_decel: float = 0.6,
                        forget_s: float = 10.0) -> Player:
    """The report's player, with the TSD and field closed over as constants.

    walk_speed: m/s used to predict where the ball will be met; ball_decel: m/s^2 of the
    ball's rolling friction (the simulator's); forget_s: reliability horizon of objects.
    """
    half_length, goal_width = field.length / 2, field.goal_width

    def init() -> wmlib.WorldModel:
        return wmlib.init_world_model(field, forget_s, forget_s, forget_s)

    def sense(wm, percepts, inbox):
        return wmlib.integrate(wm, percepts, inbox)

    def decide(params: StrategyParams, wm: wmlib.WorldModel, game: GameInfo) -> Command:
        i = game.player_index
        sit = situation(wm, game, half_length)
        # A robot that plays approach-and-kick never takes the ball under its chin, and
        # looks for a near ball it does not see (backing off from one believed just in
        # front of it, ``behaviors.BLIND_BOX``).
        gone = params.approach_kick & bh.ball_gone(sit.ball_dist,
                                                   wm.time - wm.last_update[wmlib.BALL])
        sit = sit._replace(holding=sit.holding & ~params.approach_kick,
                           ball_ok=sit.ball_ok & ~gone)
        level = tsdlib.quantize_level(attack_level(params, tsd, game))
        team = bh.team_positions(wm, i)
        targets = formation_targets(tsd, level, sit, half_length, goal_width)
        slots = bh.assign_slots(team[0], team[1], targets)
        my_slot = slots[i]
        is_goalie = my_slot == 0
        role = jnp.where(is_goalie, tsdlib.GOALIE, tsd.slot_roles[level, my_slot])
        i_grab = goes_for_ball(sit, team, slots, is_goalie, i, field)
        kick, kick_angle = shot_or_block(sit, is_goalie, params.shoot_range, half_length,
                                         goal_width)
        looking = ~sit.ball_ok & ~sit.holding
        ball_speed = jnp.linalg.norm(sit.ball_vel)
        approach, glance = kick_approach(sit, wm, ball_speed, half_length, goal_width)
        # The kicker first looks for the goal it attacks when it has not seen it lately.
        goal_slot = wmlib.GOALS.start + (sit.sign > 0).astype(jnp.int32)
        look_up = params.approach_kick & i_grab & (glance | bh.needs_goal_look(
            sit.ball_dist, ball_speed, wm.time - wm.last_update[goal_slot], sit.goal_dist))
        # A goalie blocking a ball coming at its goal blocks rather than approaches it.
        kicks_now = params.approach_kick & i_grab & ~look_up & (kick != bh.BLOCK)
        kick = jnp.where(kicks_now, approach.kick, kick)
        kick_angle = jnp.where(kicks_now, approach.angle, kick_angle)
        stand = bh.Walk(jnp.float32(0.0), jnp.float32(0.0), jnp.float32(0.0), jnp.asarray(False))
        kick_walk = jax.tree.map(lambda a, b: jnp.where(look_up, a, b), stand, approach.walk)
        walk = walk_choice(sit, wm, i_grab, looking, targets[my_slot], walk_speed,
                           ball_decel, params, field.goal_depth, kick_walk)
        back_off = gone & bh.in_blind_box(sit.ball_rel)
        walk = jax.tree.map(lambda b, w: jnp.where(back_off, b, w), bh.BACK_OFF, walk)
        looking = looking | look_up
        head = jnp.where(looking, bh.head_scan(game.time),
                         jnp.clip(sit.ball_bearing, -bh.HEAD_PAN_LIMIT, bh.HEAD_PAN_LIMIT))
        return Command(
            direction=walk.direction, speed=walk.speed, turn=walk.turn,
            owns_ball=walk.owns_ball, head_pan=head, kick=kick.astype(jnp.int32),
            kick_angle=kick_angle, role=role.astype(jnp.int32), looking=looking,
        )

    def tell(wm: wmlib.WorldModel, command: Command, game: GameInfo) -> Message:
        return Message(
            pose=wm.pose, pose_reliability=wm.pose_reliability,
            ball_xy=wm.abs[wmlib.BALL], ball_vel=wm.vel[wmlib.BALL],
            ball_reliability=wm.reliability0[wmlib.BALL],
            ball_time=wm.last_update[wmlib.BALL], role=command.role,
            holds_ball=bh.holds_ball(wm.rel[wmlib.BALL], wmlib.usable(wm)[wmlib.BALL]),
            emerg=jnp.zeros((), bool), sent_time=game.time,
        )

    return Player(init=init, sense=sense, decide=decide, tell=tell)
