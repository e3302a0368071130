"""Vision percepts and a pose estimate -> the world model's ``BeliefInput``."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.types import BeliefInput, VisionPercepts

# Reliability of a percept falls linearly from 0.9 at the robot to 0.45 at this range
# (the abstract match's camera model uses the same shape).
PERCEPT_RANGE = 4.0  # m
# Where a ball held under the chin lies in the robot frame (x forward of the torso
# origin, y left): 0.15 m ahead while the robot walks holding it (C MuJoCo).
HELD_BALL = (0.15, 0.0)  # m


def _reliability(rel: jax.Array) -> jax.Array:
    dist = jnp.linalg.norm(rel, axis=-1)
    return 0.9 * (1.0 - 0.5 * jnp.clip(dist / PERCEPT_RANGE, 0.0, 1.0))


def opponent_slots(percepts: VisionPercepts, own_team: jax.Array):
    """Robot-frame positions (4, 2) and seen flags (4,) of up to four obstacles of the
    other team's colour, nearest first (vision cannot tell robots apart); slots not seen
    hold zeros."""
    obs = percepts.obstacles
    centre = 0.5 * (obs.left + obs.right)
    dist = jnp.linalg.norm(centre, axis=-1)
    other = obs.valid & (obs.team != own_team) & jnp.isfinite(dist)
    pad = max(0, wmlib.NUM_OPPONENTS - dist.shape[0])
    # Nearest first, ties in index order (top-k's order), the others after.
    score = jnp.pad(jnp.where(other, -dist, -jnp.inf), (0, pad), constant_values=-jnp.inf)
    order = jax.lax.top_k(score, wmlib.NUM_OPPONENTS)[1]
    seen = jnp.pad(other, (0, pad))[order]
    rel = jnp.where(seen[:, None], jnp.pad(centre, ((0, pad), (0, 0)))[order], 0.0)
    return rel, seen


def goal_centre(posts: jax.Array, whole: jax.Array, goal_line: jax.Array,
                width: float = fieldlib.DEFAULT_FIELD.goal_width) -> tuple[jax.Array, jax.Array]:
    """A goal's mouth centre (2,) robot frame, m, from its posts as the image shows them
    (2, 2) (left first) and which are whole (2,) bool, and whether it is measured ()
    bool: the midpoint of two whole posts; from one, ``width / 2`` along the goal line
    (``goal_line`` (2,) unit, robot frame, from the pose estimate) toward the side the
    image cuts. A post cut by the image border or seen only in part is no measure: its
    range comes from the height it shows (metres off when its top is cut, tens of
    metres in the closed loop), and its bearing is the border's, not the post's."""
    # From the whole post, along the goal line toward the image's right (decreasing
    # bearing) for the left post, toward its left for the right one.
    post = jnp.where(whole[0], posts[0], posts[1])
    bearing_up = jnp.array([-post[1], post[0]])  # where the bearing increases
    rightward = -jnp.where(jnp.dot(goal_line, bearing_up) >= 0, 1.0, -1.0) * goal_line
    one = post + jnp.where(whole[0], 0.5, -0.5) * width * rightward
    centre = jnp.where(whole[0] & whole[1], posts.mean(0), one)
    return centre, whole[0] | whole[1]


def belief_input(percepts: VisionPercepts, time: jax.Array, pose: jax.Array,
                 pose_reliability: jax.Array, own_team: jax.Array,
                 held: jax.Array | bool = False,
                 odometry: jax.Array | None = None) -> BeliefInput:
    """One frame's ``BeliefInput``: ball, goals, beacons and opponents from the percepts
    (robot frame), the own pose (3,) from localization. Teammates come from messages
    only: vision sees a team colour, not which teammate it is. ``held`` () bool: the
    chin sensor feels the ball; then the ball is at ``HELD_BALL``, seen or not (with
    the head lowered over it, the camera sees the ball only in part, or not at all).
    ``odometry`` (3,): the robot's motion since the last frame (``BeliefInput.odometry``)."""
    lm = percepts.landmarks
    held = jnp.asarray(held, bool)
    ball = jnp.where(held, jnp.asarray(HELD_BALL, jnp.float32), percepts.ball.position[:2])
    opp_rel, opp_seen = opponent_slots(percepts, own_team)
    # The slots in order (ball, goals, beacons, teammates, opponents), built at once.
    line = jnp.stack([jnp.sin(pose[2]), jnp.cos(pose[2])])  # the field's y axis
    goals, measured = jax.vmap(goal_centre, in_axes=(0, 0, None))(lm.posts, lm.post_visible,
                                                                  line)
    rel = jnp.concatenate([ball[None], goals, lm.beacons,
                           jnp.zeros((wmlib.NUM_MATES, 2)), opp_rel]).astype(jnp.float32)
    seen = jnp.concatenate([(percepts.ball.found | held)[None], lm.goals_found & measured,
                            lm.beacons_found, jnp.zeros(wmlib.NUM_MATES, bool), opp_seen])
    finite = jnp.all(jnp.isfinite(rel), axis=-1)
    seen = seen & finite
    rel = jnp.where(finite[:, None], rel, 0.0)
    return BeliefInput(time=jnp.asarray(time, jnp.float32), pose=pose,
                       pose_reliability=pose_reliability, rel=rel, seen=seen,
                       reliability=_reliability(rel), odometry=odometry)
