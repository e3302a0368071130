"""A robot's world model (report chapter 3, Table 1; reliabilities of report section 7.4).

Objects are kept in fixed slots, each in both frames: relative (robot frame: x forward,
y left, metres) and absolute (field frame of ``aibojax.field``), with a velocity (field
frame, m/s), a reliability in [0, 1] at its last update and the time of that update.

Slots (``NUM_SLOTS`` = 14): ball 0; goals 1-2 (yellow, sky-blue); beacons 3-6 (in the
order of ``field.BEACON_NAMES``); teammates 7-9 (the other three robots of the team in
increasing index order); opponents 10-13. Goals and beacons have constant absolute
positions. The report keeps 2 beacons; we keep the 4 of the 2006 field.

Reliability decays linearly with age to zero at the slot's forget time (10 s for the
ball: "a ball last seen 10 s ago is no longer reliable"), and a slot is used only while
its reliability is positive. Percepts (relative) are converted to the field frame through
the robot's own pose; message positions (absolute) are converted to the robot frame the
same way. A fresh percept always replaces a slot; a message replaces it when its decayed
reliability (times ``MESSAGE_BELIEF``) beats the slot's.

The ball out of view keeps its robot-frame position moved by the robot's own motion
(``own_motion``; the match's abstract robots, which have no odometry, by the change of
the pose estimate), not by the pose estimate: an estimate that jumps does not carry the
ball away from where the robot saw it (its field-frame position stays where it was
seen, for the team).

Besides the slots, the world model remembers where each goal was last seen in the robot
frame (``goal_seen``), moved by the robot's own motion since: a kick aimed by it does
not depend on the pose estimate's heading (``seen_goal``). The memory is worth more than
a pose estimate's heading only for a second or two.

The robot's own motion: the translation its odometry read, and the turn of its pose
estimate, unless that turn parts from the odometry's by more than ``TURN_JUMP`` in one
frame (a jump of the estimate, not a motion) or the robot is lost; then the odometry's.
Leg odometry misreads the striker's turns (its walk round the ball, backing off,
turning at the scan's fraction: in a C MuJoCo closed loop of 32 worlds its turn over 2 s
was off by a median 19 degrees, 68 at the 90th percentile, at times with the wrong
sign), while the pose estimate, corrected by the field lines and landmarks it sees,
turned within 6 (27) degrees of the truth over the same windows.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from aibojax import field as fieldlib
from aibojax.comm.message import Inbox
from aibojax.types import BeliefInput

BALL = 0
GOALS = slice(1, 3)
BEACONS = slice(3, 7)
MATES = slice(7, 10)
OPPONENTS = slice(10, 14)
NUM_SLOTS = 14
NUM_MATES = 3
NUM_OPPONENTS = 4

MESSAGE_BELIEF = 0.8  # a teammate's word counts a little less than one's own eyes
VELOCITY_GAIN = 0.5  # low-pass gain of the velocity estimate from successive positions
VELOCITY_MAX_AGE = 1.0  # s; older positions give no velocity
MAX_SPEED = 5.0  # m/s; velocity estimates are clipped to this
# rad: a pose estimate that turns more than this off the odometry in one frame jumped
# (a reseed, a mirror fix); a frame's true turn and the leg odometry's error in it are a
# few hundredths at most (1 rad/s at 30 frames/s)
TURN_JUMP = 0.1




@struct.dataclass
class WorldModel:
    """Per-robot world model; slot arrays have leading axis NUM_SLOTS.

    time: () s. pose: (3,) own pose; pose_reliability: ().
    rel, abs, vel: (S, 2) float32 robot frame / field frame / field-frame m/s.
    reliability0: (S,) reliability at the last update; last_update: (S,) s;
    forget_s: (S,) age at which reliability reaches zero; constant: (S,) bool, absolute
    position fixed (goals, beacons).
    mate_role: (3,) int32 last reported role; mate_holds_ball: (3,) bool;
    mate_dead: (3,) bool, from the link tracker.
    goal_seen: (2, 2) float32 robot frame, m: each goal's centre (yellow, sky-blue) where
    it was last seen (at ``last_update[GOALS]``), moved by the robot's motion since.
    """

    time: jax.Array
    pose: jax.Array
    pose_reliability: jax.Array
    rel: jax.Array
    abs: jax.Array
    vel: jax.Array
    reliability0: jax.Array
    last_update: jax.Array
    forget_s: jax.Array
    constant: jax.Array
    mate_role: jax.Array
    mate_holds_ball: jax.Array
    mate_dead: jax.Array
    goal_seen: jax.Array


def to_field(pose: jax.Array, rel: jax.Array) -> jax.Array:
    """Robot-frame points (..., 2) -> field frame, for pose (3,) = (x, y, theta)."""
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    x, y = rel[..., 0], rel[..., 1]
    return jnp.stack([pose[0] + c * x - s * y, pose[1] + s * x + c * y], axis=-1)


def to_robot(pose: jax.Array, xy: jax.Array) -> jax.Array:
    """Field-frame points (..., 2) -> robot frame, for pose (3,) = (x, y, theta)."""
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    dx, dy = xy[..., 0] - pose[0], xy[..., 1] - pose[1]
    return jnp.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)


def init_world_model(
    field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
    ball_forget_s: float = 10.0,
    robot_forget_s: float = 10.0,
    landmark_forget_s: float = 10.0,
) -> WorldModel:
    """An empty world model: nothing known except the landmarks' absolute positions."""
    s = NUM_SLOTS
    absolute = jnp.zeros((s, 2), jnp.float32)
    absolute = absolute.at[GOALS].set(fieldlib.goal_centres(field))
    absolute = absolute.at[BEACONS].set(fieldlib.beacon_positions(field))
    forget = jnp.full((s,), robot_forget_s, jnp.float32)
    forget = forget.at[BALL].set(ball_forget_s)
    forget = forget.at[GOALS].set(landmark_forget_s).at[BEACONS].set(landmark_forget_s)
    constant = jnp.zeros((s,), bool).at[GOALS].set(True).at[BEACONS].set(True)
    return WorldModel(
        time=jnp.zeros((), jnp.float32),
        pose=jnp.zeros(3, jnp.float32),
        pose_reliability=jnp.zeros((), jnp.float32),
        rel=jnp.zeros((s, 2), jnp.float32),
        abs=absolute,
        vel=jnp.zeros((s, 2), jnp.float32),
        reliability0=jnp.zeros((s,), jnp.float32),
        last_update=jnp.full((s,), -1e3, jnp.float32),
        forget_s=forget,
        constant=constant,
        mate_role=jnp.zeros(NUM_MATES, jnp.int32),
        mate_holds_ball=jnp.zeros(NUM_MATES, bool),
        mate_dead=jnp.zeros(NUM_MATES, bool),
        goal_seen=jnp.zeros((2, 2), jnp.float32),
    )


def motion_between(pose_before: jax.Array, pose_after: jax.Array) -> jax.Array:
    """(3,) the motion (dx, dy, dtheta) from one field pose (3,) to another, in the
    robot frame of the first (the odometry that would take one to the other)."""
    d = to_robot(pose_before, pose_after[:2])
    turn = (pose_after[2] - pose_before[2] + jnp.pi) % (2 * jnp.pi) - jnp.pi
    return jnp.concatenate([d, turn[None]])


def own_motion(wm: WorldModel, percepts: BeliefInput) -> jax.Array:
    """(3,) the robot's motion since the last update (dx, dy m in the robot frame then,
    dtheta rad): the odometry's translation with the pose estimate's turn where that
    turn is within ``TURN_JUMP`` of the odometry's and the robot is not lost (pose
    reliability 0), else the odometry; without odometry, the pose estimate's change."""
    estimated = motion_between(wm.pose, percepts.pose)
    if percepts.odometry is None:
        return estimated
    odo = percepts.odometry
    off = (estimated[2] - odo[2] + jnp.pi) % (2 * jnp.pi) - jnp.pi
    trust = (jnp.abs(off) < TURN_JUMP) & (percepts.pose_reliability > 0)
    return jnp.concatenate([odo[:2], jnp.where(trust, estimated[2:], odo[2:])])


def seen_goal(wm: WorldModel, goal: jax.Array, max_age: float) -> tuple[jax.Array, jax.Array]:
    """Where goal ``goal`` () int32 (0 yellow, 1 sky-blue) was seen: (robot-frame
    position (2,) m carried by the robot's motion, () bool seen within ``max_age`` s)."""
    age = wm.time - wm.last_update[GOALS][goal]
    return wm.goal_seen[goal], age <= max_age


def decayed(r0: jax.Array, age: jax.Array, forget_s: jax.Array) -> jax.Array:
    """Reliability ``r0`` after ``age`` seconds: linear decay to 0 at ``forget_s``."""
    return r0 * jnp.clip(1.0 - age / forget_s, 0.0, 1.0)


def reliability(wm: WorldModel, time: jax.Array | None = None) -> jax.Array:
    """(NUM_SLOTS,) float32 current reliability of every slot at ``time`` (default: the
    world model's time)."""
    t = wm.time if time is None else time
    return decayed(wm.reliability0, t - wm.last_update, wm.forget_s)


def usable(wm: WorldModel, time: jax.Array | None = None) -> jax.Array:
    """(NUM_SLOTS,) bool: the slot may be used in decisions (reliability above zero)."""
    return reliability(wm, time) > 0.0


def _message_candidates(wm: WorldModel, inbox: Inbox, t: jax.Array):
    """Per-slot candidates from messages: (decayed reliability (S,), r0 (S,), time (S,),
    abs (S, 2), vel (S, 2))."""
    m = inbox.messages
    ok = inbox.received & ~inbox.mate_dead
    ball_r0 = jnp.where(ok, m.ball_reliability * MESSAGE_BELIEF, 0.0)
    ball_now = decayed(ball_r0, t - m.ball_time, wm.forget_s[BALL])
    best = jnp.argmax(ball_now)
    mate_r0 = jnp.where(ok, m.pose_reliability * MESSAGE_BELIEF, 0.0)

    r0 = _ball_and_mates(ball_r0[best], mate_r0, 0.0)
    when = _ball_and_mates(m.ball_time[best], m.sent_time, -1e3)
    xy = _ball_and_mates(m.ball_xy[best], m.pose[:, :2], 0.0)
    vel = _ball_and_mates(m.ball_vel[best], jnp.zeros((NUM_MATES, 2)), 0.0)
    return decayed(r0, t - when, wm.forget_s), r0, when, xy, vel


def _ball_and_mates(ball: jax.Array, mates: jax.Array, rest: float) -> jax.Array:
    """(NUM_SLOTS, ...) float32: ``ball`` (...) in the ball slot, ``mates`` (3, ...) in
    the teammate slots, ``rest`` elsewhere (one concatenation, not a scatter per part)."""
    def fill(start: int, stop: int) -> jax.Array:
        return jnp.full((stop - start, *ball.shape), rest, jnp.float32)

    parts = [ball[None], fill(BALL + 1, MATES.start), mates, fill(MATES.stop, NUM_SLOTS)]
    return jnp.concatenate([p.astype(jnp.float32) for p in parts])


def integrate(wm: WorldModel, percepts: BeliefInput, inbox: Inbox) -> WorldModel:
    """Update the world model with this cycle's percepts and messages (pure, unbatched)."""
    t = percepts.time
    pose = percepts.pose
    now = reliability(wm, t)
    seen_xy = to_field(pose, percepts.rel)
    msg_now, msg_r0, msg_time, msg_xy, msg_vel = _message_candidates(wm, inbox, t)

    take_msg = ~percepts.seen & (msg_now > now)
    update = percepts.seen | take_msg
    new_xy = jnp.where(percepts.seen[:, None], seen_xy, msg_xy)
    new_time = jnp.where(percepts.seen, t, msg_time)

    dt = new_time - wm.last_update
    fresh = (dt > 1e-3) & (dt < VELOCITY_MAX_AGE) & (now > 0)
    raw = (new_xy - wm.abs) / jnp.maximum(dt, 1e-3)[:, None]
    filtered = jnp.where(fresh[:, None], VELOCITY_GAIN * raw + (1 - VELOCITY_GAIN) * wm.vel,
                         0.0)
    ball_from_msg = (jnp.arange(NUM_SLOTS) == BALL) & take_msg
    new_vel = jnp.where(ball_from_msg[:, None], msg_vel, filtered)
    speed = jnp.linalg.norm(new_vel, axis=-1, keepdims=True)
    new_vel = new_vel * jnp.minimum(1.0, MAX_SPEED / jnp.maximum(speed, 1e-9))

    dynamic_update = update & ~wm.constant
    absolute = jnp.where(dynamic_update[:, None], new_xy, wm.abs)
    m = inbox.messages
    heard = inbox.received & ~inbox.mate_dead
    moved = own_motion(wm, percepts)
    # An unseen ball (no message either) stays where it was relative to the robot, moved
    # by the robot's own motion: a jump of the pose estimate does not move it.
    carried = (jnp.arange(NUM_SLOTS) == BALL) & ~update
    rel = jnp.where(percepts.seen[:, None], percepts.rel,
                    jnp.where(carried[:, None], to_robot(moved, wm.rel),
                              to_robot(pose, absolute)))
    # A point fixed on the field, seen at p before the robot moved by (d, dtheta) in its
    # own frame, lies at R(-dtheta) (p - d) after: ``to_robot`` with the motion as pose.
    goal_seen = jnp.where(percepts.seen[GOALS][:, None], percepts.rel[GOALS],
                          to_robot(moved, wm.goal_seen))
    return wm.replace(
        time=t,
        pose=pose,
        pose_reliability=percepts.pose_reliability,
        rel=rel,
        abs=absolute,
        vel=jnp.where(dynamic_update[:, None], new_vel, wm.vel),
        reliability0=jnp.where(update, jnp.where(percepts.seen, percepts.reliability,
                                                 msg_r0), wm.reliability0),
        last_update=jnp.where(update, new_time, wm.last_update),
        mate_role=jnp.where(heard, m.role, wm.mate_role),
        mate_holds_ball=jnp.where(heard, m.holds_ball, wm.mate_holds_ball & ~inbox.mate_dead),
        mate_dead=inbox.mate_dead,
        goal_seen=goal_seen,
    )
