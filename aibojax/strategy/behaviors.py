"""Individual behaviours (report section 7.4): roles, grabbing, looking, walking and shooting.

Everything here is a pure function of one robot's world model and the game state, so a
team is ``jax.vmap`` over its robots. Frames: field frame of ``aibojax.field``; the team
frame is the field frame rotated so that +x points at the opponent goal
(``team_xy = attack_sign * field_xy``); robot frame x forward, y left.

Walk commands follow the report's four arguments (degree, direction, speed, ball
ownership) in SI form: ``turn`` in [-1, 1] is the rotation while walking as a fraction of
the maximum turn rate, positive to the left (the report's degree, where 90 means turn right
at full rate, is ``-90 * turn``); ``direction`` (rad) is the direction of travel in the
robot frame; ``speed`` in [0, 1] a fraction of the walk's top speed in that direction.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import NamedTuple

import jax
import jax.numpy as jnp

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.belief.prediction import intercept_point
from aibojax.motion.skills import KICK_NAMES, NO_KICK  # noqa: F401 (re-exported)
from aibojax.robot import constants as C

# Blocking skills used as kicks, named by ``aibojax.motion.skills.KICK_NAMES`` (kick k
# plays skill k): (name, ball speed m/s, angle rad in the robot frame, duration s). The
# head kick is mirrored toward the side the goal is on.
KICKS = tuple(zip(KICK_NAMES, (3.0, 2.2, 2.2, 1.6, 2.0, 0.0),
                  (0.0, jnp.pi / 4, -jnp.pi / 4, jnp.pi / 2, 0.0, 0.0),
                  (1.0, 1.2, 1.2, 0.6, 0.8, 0.6), strict=True))
# The goalie's block drops with its legs spread, its body a wide obstacle the ball
# bounces off (``aibojax.match.robots.BLOCK_HALF_SPAN``); no ball speed.
STRAIGHT, LEFT, RIGHT, HEAD, CHEST, BLOCK = range(len(KICKS))
KICK_SPEED = jnp.asarray([k[1] for k in KICKS], jnp.float32)
KICK_ANGLE = jnp.asarray([k[2] for k in KICKS], jnp.float32)
KICK_DURATION = jnp.asarray([k[3] for k in KICKS], jnp.float32)

# Ball "under the chin": robot-frame box in which the robot holds (and can kick) the ball.
CHIN_X = (0.0, 0.2)
CHIN_HALF_WIDTH = 0.09
HEAD_PAN_LIMIT = float(C.HEAD_JOINT_RANGE[1, 1])  # rad, the pan joint's (symmetric) limit
SCAN_PERIOD = 1.6  # s, one head sweep while looking


def wrap_angle(a: jax.Array) -> jax.Array:
    """Angle(s) wrapped to [-pi, pi)."""
    return (a + jnp.pi) % (2 * jnp.pi) - jnp.pi


class Walk(NamedTuple):
    """A walk command (scalars): direction () rad of travel in the robot frame, speed ()
    in [0, 1], turn () in [-1, 1] (+ = left), owns_ball () bool (keep it under the chin)."""

    direction: jax.Array
    speed: jax.Array
    turn: jax.Array
    owns_ball: jax.Array


def walk_to(target_rel: jax.Array, face_bearing: jax.Array, owns_ball=False,
            slow_radius: float = 0.3) -> Walk:
    """Walk to a robot-frame point (2,) while turning toward ``face_bearing`` (rad, robot
    frame); slows down within ``slow_radius`` metres."""
    dist = jnp.linalg.norm(target_rel)
    direction = jnp.arctan2(target_rel[1], target_rel[0])
    speed = jnp.clip(dist / slow_radius, 0.0, 1.0)
    turn = jnp.clip(wrap_angle(face_bearing) / 0.5, -1.0, 1.0)
    return Walk(direction, speed, turn, jnp.asarray(owns_ball))


def choose_walk(walks: Sequence[Walk], choice: jax.Array) -> Walk:
    """The walk ``walks[choice]`` for a traced index ``choice`` () int32."""
    return jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs])[choice], *walks)


def holds_ball(ball_rel: jax.Array, ball_usable: jax.Array) -> jax.Array:
    """() bool: the ball is known and under the chin."""
    in_box = (ball_rel[0] >= CHIN_X[0]) & (ball_rel[0] <= CHIN_X[1]) & (
        jnp.abs(ball_rel[1]) <= CHIN_HALF_WIDTH)
    return ball_usable & in_box


def select_shot(goal_bearing: jax.Array, goal_distance: jax.Array,
                near: float = 1.2) -> tuple[jax.Array, jax.Array]:
    """Shot from the goal's bearing (rad, robot frame) and distance (m): (kick int32,
    angle float32 rad).

    Goal ahead (|bearing| <= 20 deg): straight kick when far, the quicker chest kick when
    near; 20..70 deg: the left or right kick; beyond 70 deg: the head kick, toward the
    goal's side.
    """
    b = wrap_angle(goal_bearing)
    ahead = jnp.abs(b) <= jnp.deg2rad(20.0)
    side = jnp.abs(b) <= jnp.deg2rad(70.0)
    kick = jnp.where(
        ahead, jnp.where(goal_distance > near, STRAIGHT, CHEST),
        jnp.where(side, jnp.where(b > 0, LEFT, RIGHT), HEAD),
    ).astype(jnp.int32)
    angle = jnp.where(kick == HEAD, jnp.sign(b) * KICK_ANGLE[HEAD], KICK_ANGLE[kick])
    return kick, angle


_PERMUTATIONS = jnp.asarray(list(itertools.permutations(range(4))), jnp.int32)  # (24, 4)


def assign_slots(positions: jax.Array, alive: jax.Array, targets: jax.Array,
                 goalie: int = 0, goalie_bias: float = 5.0) -> jax.Array:
    """Slot of each player, (4,) int32, by the cheapest of the 24 permutations.

    positions, targets: (4, 2) field frame; alive: (4,) bool. Slots are filled in priority
    order: with n players alive, slots 0..n-1 are taken and the dead hold the rest, so a
    dead teammate's role is taken over. Player ``goalie`` keeps slot 0 while alive
    (``goalie_bias`` metres of extra cost for anyone else there).
    """
    n_alive = jnp.sum(alive)
    dist = jnp.linalg.norm(positions[:, None, :] - targets[None, :, :], axis=-1)  # (P, S)
    bias = jnp.where((jnp.arange(4)[:, None] != goalie) & (jnp.arange(4)[None, :] == 0)
                     & alive[goalie], goalie_bias, 0.0)
    filled = jnp.arange(4)[None, :] < n_alive
    cost = jnp.where(alive[:, None], jnp.where(filled, dist + bias, 1e4),
                     jnp.where(filled, 1e4, 0.0))
    terms = cost[jnp.arange(4)[None, :], _PERMUTATIONS]  # (24, 4)
    # Added in player order, not by a reduction whose order the compiler picks: swapping
    # two teammates believed on one spot is an exact tie up to rounding, broken then the
    # same way in every program.
    total = ((terms[:, 0] + terms[:, 1]) + terms[:, 2]) + terms[:, 3]
    return _PERMUTATIONS[jnp.argmin(total)]


def grabber(positions: jax.Array, alive: jax.Array, slots: jax.Array,
            ball_xy: jax.Array, ball_in_own_area: jax.Array,
            holding: jax.Array) -> jax.Array:
    """Index (int32) of the player who goes for the ball: one already holding it, else the
    closest alive field player; the goalie only when the ball is in its penalty area."""
    dist = jnp.linalg.norm(positions - ball_xy, axis=-1)
    eligible = alive & ((slots != 0) | ball_in_own_area)
    score = jnp.where(eligible, dist, 1e4) - jnp.where(holding & alive, 1e3, 0.0)
    return jnp.argmin(score).astype(jnp.int32)


def team_positions(wm: wmlib.WorldModel, player_index: jax.Array
                   ) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """The team as this robot believes it, in team order: (positions (4, 2), alive (4,),
    known (4,) position usable, holding (4,)); own entry from its pose, teammates from
    the world model."""
    k = jnp.arange(4)
    own = k == player_index
    mate = jnp.where(k > player_index, k - 1, jnp.minimum(k, 2))  # teammate slot of k
    pos = jnp.where(own[:, None], wm.pose[:2], wm.abs[wmlib.MATES][mate])
    alive = own | ~wm.mate_dead[mate]
    known = own | wmlib.usable(wm)[wmlib.MATES][mate]
    holding = ~own & wm.mate_holds_ball[mate]
    return pos, alive, known, holding


GOALIE_ARC_RADIUS = 0.35  # m from the goal centre, inside the penalty area
BLOCK_RANGE = 1.2  # m, ball distance within which the goalie blocks a ball coming at goal
BLOCK_TIME = 0.8  # s, ... and which reaches the goal line within this time
DEFENDER_LANE_DEPTH = 1.1  # m from the own goal centre along the ball-goal line
CONTEST_RANGE = 0.35  # m, field players this close to the ball contest it


def goalie_target(ball_team_xy: jax.Array, half_length: float, goal_width: float
                  ) -> jax.Array:
    """(2,) team-frame goalie position: on an arc of ``GOALIE_ARC_RADIUS`` about the own
    goal centre, on the line from the goal centre to the ball (report section 7.4: between ball and
    goal), kept in front of the goal line and inside the goal's width."""
    centre = jnp.stack([jnp.float32(-half_length), jnp.float32(0.0)])
    d = ball_team_xy - centre
    u = d / jnp.maximum(jnp.linalg.norm(d), 1e-6)
    # A ball behind the goal line still puts the goalie in front of the goal.
    u = jnp.stack([jnp.maximum(u[0], 0.25), u[1]])
    u = u / jnp.linalg.norm(u)
    p = centre + GOALIE_ARC_RADIUS * u
    return jnp.stack([p[0], jnp.clip(p[1], -0.45 * goal_width, 0.45 * goal_width)])


def lane_target(ball_team_xy: jax.Array, half_length: float, offset: jax.Array
                ) -> jax.Array:
    """(2,) team-frame place of a defender marking the ball-side lane: on the line from
    the own goal centre to the ball, ``DEFENDER_LANE_DEPTH`` from the goal (at most 60%
    of the way to the ball), shifted ``offset`` metres across the line (+ = left)."""
    centre = jnp.stack([jnp.float32(-half_length), jnp.float32(0.0)])
    d = ball_team_xy - centre
    dist = jnp.maximum(jnp.linalg.norm(d), 1e-6)
    u = d / dist
    depth = jnp.minimum(DEFENDER_LANE_DEPTH, 0.6 * dist)
    perp = jnp.stack([-u[1], u[0]])
    return centre + depth * u + offset * perp


def ball_coming_at_goal(ball_team_xy: jax.Array, ball_team_vel: jax.Array,
                        half_length: float, goal_width: float) -> jax.Array:
    """() bool: the ball rolls toward the own goal line (team frame, -x) faster than 0.5
    m/s, reaches it within ``BLOCK_TIME`` and its straight path crosses it within the
    goal mouth plus a margin."""
    vx = ball_team_vel[0]
    toward = (vx < -0.5) & (ball_team_xy[0] > -half_length)
    t = (ball_team_xy[0] + half_length) / jnp.maximum(-vx, 1e-6)
    y_at_line = ball_team_xy[1] + t * ball_team_vel[1]
    return toward & (t < BLOCK_TIME) & (jnp.abs(y_at_line) < goal_width / 2 + 0.15)


def in_own_penalty_area(ball_team_xy: jax.Array, field: fieldlib.Field) -> jax.Array:
    """() bool: a team-frame point (2,) lies inside the own (-x) penalty area."""
    return (ball_team_xy[0] < -field.half_length + field.penalty_depth) & (
        jnp.abs(ball_team_xy[1]) < field.penalty_width / 2)


def head_scan(time: jax.Array) -> jax.Array:
    """Head pan (rad) of the look-around sweep at ``time`` (s)."""
    return 0.9 * HEAD_PAN_LIMIT * jnp.sin(2 * jnp.pi * time / SCAN_PERIOD)


def grab_approach(robot_xy, ball_xy, ball_vel, goal_xy, robot_speed: float, decel: float,
                  behind: float = 0.2) -> jax.Array:
    """(2,) field-frame point to walk to when grabbing: the predicted meeting point, moved
    behind the ball (on the side away from the goal) while still far from it."""
    meet = intercept_point(robot_xy, ball_xy, ball_vel, robot_speed, decel)
    to_goal = goal_xy - meet
    u = to_goal / jnp.maximum(jnp.linalg.norm(to_goal), 1e-6)
    far = jnp.linalg.norm(meet - robot_xy) > 2 * behind
    return jnp.where(far, meet - behind * u, meet)


# Approach-and-kick: the striker's kick from a standing approach is the forward kick,
# where it wants the ball in the robot frame (m) and how far off it may lie (m, along and
# across the heading). From a C MuJoCo sweep of the learned kicks (calibrated servos, ball
# offsets on a 5 mm grid about the skill's ready position): it turns the ball about 18
# degrees per cm the ball lies off across (straight at y = 0.097 m; 2 cm off, 30
# degrees) and rolls it 1.5-1.9 m for x = 0.14-0.18 m. The side kicks held 45 +- 4
# degrees in that sweep, from a robot standing still; fired at the end of the walking
# approach in the closed loop they did not (41 side kicks of the striker runs, C MuJoCo:
# the ball moved a median 0.3 m, 40 degrees off the kick's direction, one moved over
# 0.5 m within 20 degrees of it; of 63 forward kicks 52 did, median 8 degrees off).
KICK_SPOT = jnp.asarray([0.15, 0.097], jnp.float32)
SPOT_TOLERANCE = jnp.asarray([0.02, 0.008], jnp.float32)
# In the closed loop the forward kick's direction follows where across the ball lies:
# 84 forward kicks of the striker runs (C MuJoCo, ball moved 0.4 m or more) went a median
# -6, -2, 0, +6 and +17 degrees off the heading for the ball at y = 0.088, 0.093, 0.097,
# 0.101 and 0.106 m: about 13 degrees per cm (the sweep: 18). The kick fires when the
# direction so predicted, not the heading, is within ``AIM_TOLERANCE`` of the shot.
KICK_TURN = float(jnp.deg2rad(13.0)) / 0.01  # rad per m the ball lies left of the spot
AIM_TOLERANCE = jnp.deg2rad(12.0)  # rad, heading error at which the kick still fires
STANDOFF = 0.25  # m behind the spot a robot not yet behind the ball walks to first
STILL_BALL = 0.4  # m/s, a ball faster than this is not kicked (it would leave the spot)
# The approach's walk. The learned walk in physics (C MuJoCo, calibrated servos, fixed
# commands held 3 s) translates in any direction at full stride, 0.36-0.55 m/s (0.54
# ahead, 0.38 sideways, 0.52 back), roughly in proportion to the speed fraction below it,
# and keeps that speed while turning gently (0.43 m/s and 0.75 rad/s at a turn fraction
# of 0.2); but turn fractions beyond about 0.2 alias the stride: 0.25-0.4 and 0.8
# turn the robot the wrong way, 0.5-1.0 at most 0.9 rad/s. So the approach walks
# straight at its target in whatever direction that lies (the omnidirectional walk: no
# turning toward where it goes and back), turning toward the kick's aim meanwhile at no
# more than ``MAX_TURN``, and creeps at no less than ``CREEP`` of full speed until on
# the spot.
CREEP = 0.25
TURN_GAIN = 1.0  # turn fraction per radian of aim error
MAX_TURN = 0.2

# Before a kick the robot makes sure of the goal it aims at: a robot near a still ball
# that has not seen that goal for ``GOAL_FRESH`` s stops and sweeps its head up (its
# estimate's heading may have drifted 10-60 degrees while the head followed the ball;
# the goal posts give the localizer the heading back). The final approach from there
# takes 1-2 s with the head on the ball, so the window must outlast it.
# Within ``NEAR_GOAL`` of the goal it does not: the mouth is wide there, and too wide for
# the camera (57 degrees) to show a post whole with the other, so a look up might never
# end.
LOOK_UP_RANGE = 0.5  # m, ball distance within which the robot looks up before kicking
GOAL_FRESH = 3.0  # s
NEAR_GOAL = 1.2  # m


# The kick is aimed at the goal where the robot last saw it, carried on the robot's motion
# (``belief.model.seen_goal``), while that sighting is at most ``GOAL_MEMORY_S`` old: in
# the closed loop (C MuJoCo, PLPDL, 95 kicks) a goal bearing carried 1 s on leg odometry
# was off by 7 degrees (median; 22 at the 90th percentile), the pose estimate's heading
# by 9 (38); carried 2 s, 11 (35) against 9 (39). A kicker on its spot whose attacked
# goal is older than that looks up for it before it kicks, and kicks only on a ball
# seen within ``BALL_FRESH`` s (while it looked up, the ball was carried by the pose).
GOAL_MEMORY_S = 1.5  # s
BALL_FRESH = 0.3  # s


def needs_goal_look(ball_dist: jax.Array, ball_speed: jax.Array, goal_age: jax.Array,
                    goal_dist: jax.Array) -> jax.Array:
    """() bool: a robot about to kick should look for the goal first. ball_dist () m,
    ball_speed () m/s, goal_age () s since it last saw the goal it attacks, goal_dist ()
    m to it (as the pose estimate has it)."""
    return ((ball_dist < LOOK_UP_RANGE) & (ball_speed < STILL_BALL) & (goal_age > GOAL_FRESH)
            & (goal_dist > NEAR_GOAL))


# A ball beside the goal near its line sees the goal mouth under a narrow angle: a shot
# from there must hold a few degrees, and a kick off by more sends the ball over the goal
# line, out (put back 1 m toward the own goal). So a ball within ``BESIDE_DEPTH`` of the
# goal line, wider than the mouth and seeing it under less than ``MIN_MOUTH``, is kicked
# instead toward the point ``SETUP_DEPTH`` in front of the goal's centre: the kick rolls
# it 1.5-1.9 m across the front of the goal, to where the mouth is wide for the next.
BESIDE_DEPTH = 0.6  # m
MIN_MOUTH = jnp.deg2rad(25.0)  # rad
SETUP_DEPTH = 0.7  # m


def mouth_angle(ball_team: jax.Array, half_length: float, goal_width: float) -> jax.Array:
    """() rad, the angle under which a team-frame point (2,) sees the opponent goal's
    mouth (between its posts at x = ``half_length``, y = +-``goal_width`` / 2)."""
    posts = jnp.asarray([[half_length, goal_width / 2], [half_length, -goal_width / 2]])
    a, b = posts[0] - ball_team, posts[1] - ball_team
    return jnp.abs(jnp.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))


def beside_goal(ball_team: jax.Array, half_length: float, goal_width: float) -> jax.Array:
    """() bool: a team-frame ball (2,) beside the opponent goal near its line, where it
    is set up in front of the goal rather than shot (see ``MIN_MOUTH``)."""
    near_line = ball_team[0] > half_length - BESIDE_DEPTH
    wide = jnp.abs(ball_team[1]) > goal_width / 2
    return near_line & wide & (mouth_angle(ball_team, half_length, goal_width) < MIN_MOUTH)


def setup_point(half_length: float) -> jax.Array:
    """(2,) team-frame point a ball beside the goal is kicked toward."""
    return jnp.asarray([half_length - SETUP_DEPTH, 0.0], jnp.float32)


# Where a shot at the goal aims: the middle of the widest part of the mouth, as the ball
# sees it, that no opponent between the ball and the goal covers, placed ``AIM_DEPTH``
# behind the goal line, so the forward kick's own spread (15-25 degrees wide when
# vision's ball is 2-3 cm off across at the spot) has the most room on both sides. With
# the mouth free that is the bisector of its angle. Aimed at the middle of the goal
# line, a ball on that line beside the middle is kicked along the line; aimed across the
# mouth toward the ball's side, a ball near a post was shot a few degrees inside that
# post (from (2.6, 0.5) m: 3 of the mouth's 39 degrees) and past it, in 5 of 7 misses of
# the closed-loop striker; and in 4v4 physics matches against switched-off robots the
# shots at the mouth's middle stopped against the keeper standing in it.
AIM_DEPTH = 0.15  # m, half the goal's depth
# An opponent covers the directions that pass within this of its centre: half an
# ERS-7's width across its legs (about 0.2 m) plus the ball's radius (0.04 m).
BLOCKER_REACH = 0.14  # m


def shot_target(ball_team: jax.Array, half_length: float, goal_width: float,
                blockers: jax.Array | None = None,
                blocker_ok: jax.Array | None = None) -> jax.Array:
    """(2,) team-frame point a shot from the team-frame ball (2,) at the opponent goal
    aims at (see ``AIM_DEPTH``). ``blockers`` (K, 2) team-frame opponents, those flagged
    in ``blocker_ok`` (K,) bool counted where they stand between the ball and the goal
    line; where they cover the whole mouth, its bisector."""
    if blockers is None:
        blockers, blocker_ok = jnp.zeros((0, 2), jnp.float32), jnp.zeros((0,), bool)
    bearing = lambda p: jnp.arctan2(p[..., 1] - ball_team[1], p[..., 0] - ball_team[0])  # noqa: E731
    left = bearing(jnp.asarray([half_length, goal_width / 2], jnp.float32))
    right = bearing(jnp.asarray([half_length, -goal_width / 2], jnp.float32))
    rel = blockers - ball_team
    dist = jnp.linalg.norm(rel, axis=-1)
    ahead = blocker_ok & (rel[:, 0] > 0.0) & (blockers[:, 0] < half_length)
    centre = bearing(blockers)
    spread = jnp.arcsin(jnp.clip(BLOCKER_REACH / jnp.maximum(dist, 1e-6), 0.0, 1.0))

    def clearance(a):  # rad to the nearest post or covered direction, negative inside one
        covered = jnp.where(ahead, jnp.abs(a - centre) - spread, jnp.inf)
        return jnp.minimum(jnp.minimum(a - right, left - a), covered.min(initial=jnp.inf))

    # The widest free stretch's middle lies halfway between two of its edges.
    edges = jnp.concatenate([jnp.stack([right, left]), centre - spread, centre + spread])
    mids = 0.5 * (edges[:, None] + edges[None]).reshape(-1)
    scores = jax.vmap(clearance)(mids)
    middle = 0.5 * (left + right)
    aim = jnp.where(scores.max() > 0.0, mids[jnp.argmax(scores)], middle)
    # A ball on or past the goal line (in the goal, or out) still gets a point ahead.
    depth = jnp.maximum(half_length + AIM_DEPTH - ball_team[0], 0.05)
    return ball_team + depth * jnp.stack([1.0, jnp.tan(jnp.clip(aim, -1.4, 1.4))])


# The head tracks a ball within ``GONE_RANGE``; one believed there but not seen for
# ``GONE_AFTER`` s is not there (kicked away out of view, or moved with a jump of the
# pose estimate that carries it): the kicker looks for it instead of standing at it.
GONE_RANGE = 0.6  # m
GONE_AFTER = 2.0  # s


# Looking for one believed just in front (``BLIND_BOX``, robot frame: x from, x to,
# |y| up to, m), the robot backs off while it turns (``BACK_OFF``) rather than turning
# in place: there it lies under the chin or at the front legs, where the camera does
# not reach at the scanning tilt and turning in place never brings it into view (C
# MuJoCo closed loop, true pose: robots turned in place for 4-6 s beside such balls).
BLIND_BOX = (-0.05, 0.35, 0.25)
BACK_OFF = Walk(jnp.float32(jnp.pi), jnp.float32(0.5), jnp.float32(MAX_TURN), jnp.asarray(False))


def in_blind_box(ball_rel: jax.Array) -> jax.Array:
    """() bool: a robot-frame ball (2,) lies in ``BLIND_BOX``."""
    return ((ball_rel[0] > BLIND_BOX[0]) & (ball_rel[0] < BLIND_BOX[1])
            & (jnp.abs(ball_rel[1]) < BLIND_BOX[2]))


def ball_gone(ball_dist: jax.Array, ball_age: jax.Array) -> jax.Array:
    """() bool: the believed ball, ``ball_dist`` () m away and last seen ``ball_age`` ()
    s ago, should have been seen by now."""
    return (ball_dist < GONE_RANGE) & (ball_age > GONE_AFTER)


class KickApproach(NamedTuple):
    """The striker's approach-and-kick (scalars): the walk, the kick to fire now
    (``STRAIGHT``, or ``NO_KICK`` while still approaching), the direction it sends the
    ball (rad, robot frame) and the spot error (2,) m of the ball in the robot frame."""

    walk: Walk
    kick: jax.Array
    angle: jax.Array
    spot_error: jax.Array


def _rot(a: jax.Array) -> jax.Array:
    """(2, 2) the rotation by ``a`` rad."""
    c, s = jnp.cos(a), jnp.sin(a)
    return jnp.stack([jnp.stack([c, -s]), jnp.stack([s, c])])


def _approach_walk(target: jax.Array, aim: jax.Array) -> Walk:
    """Walk to ``target`` (2,) robot frame, m, turning by ``aim`` (rad) on the way."""
    dist = jnp.linalg.norm(target)
    direction = jnp.arctan2(target[1], target[0])
    speed = jnp.where(dist > 0.005, jnp.clip(dist / 0.15, CREEP, 1.0), 0.0)
    turn = jnp.clip(TURN_GAIN * wrap_angle(aim), -MAX_TURN, MAX_TURN)
    return Walk(direction, speed, turn, jnp.asarray(False))


def approach_kick(ball_rel: jax.Array, goal_rel: jax.Array, ball_speed: jax.Array
                  ) -> KickApproach:
    """Walk to the point from which the forward kick sends the ball at ``goal_rel``, and
    kick there.

    ball_rel, goal_rel: (2,) robot frame, m; ball_speed () m/s. The kick's spot: the
    robot pose, turned to face along the ball-to-goal line, that has the ball at
    ``KICK_SPOT``. A robot not behind the spot (within a 45-degree cone behind it, along
    the shot) walks first to ``STANDOFF`` behind it, passing beside the ball rather than
    through it. The kick fires when the ball is within ``SPOT_TOLERANCE`` of its spot,
    the direction it would go (``KICK_TURN``) within ``AIM_TOLERANCE`` of the shot and
    the ball slower than ``STILL_BALL``; the angle returned is that direction.
    """
    to_goal = goal_rel - ball_rel
    shot = jnp.arctan2(to_goal[1], to_goal[0])  # also the robot's turn still needed
    # Kick frame: origin at the ball, x along the shot.
    robot_k = _rot(-shot) @ -ball_rel
    spot_k = -KICK_SPOT
    offset = robot_k - spot_k
    behind = -offset[0] >= jnp.abs(offset[1]) - 0.03
    side = jnp.where(robot_k[1] >= 0, 1.0, -1.0)
    beside = (robot_k[0] > spot_k[0] - 0.05) & (jnp.abs(robot_k[1]) < 0.2)
    waypoint = jnp.stack([spot_k[0] - STANDOFF,
                          jnp.where(beside, side * 0.3, spot_k[1])])
    target_k = jnp.where(behind, spot_k, waypoint)
    target = ball_rel + _rot(shot) @ target_k
    walk = _approach_walk(target, shot)
    error = ball_rel - KICK_SPOT
    direction = KICK_TURN * error[1]  # where the kick would send the ball from here
    ready = (jnp.all(jnp.abs(error) <= SPOT_TOLERANCE)
             & (jnp.abs(wrap_angle(shot - direction)) <= AIM_TOLERANCE)
             & (ball_speed < STILL_BALL))
    return KickApproach(walk, jnp.where(ready, STRAIGHT, NO_KICK).astype(jnp.int32),
                        direction, error)
