"""Abstract robots of the match: camera percepts, walking with speed limits and noise,
collisions, and their touches of the ball (pushing, dribbling, kicking).

Eight robots, 0..3 team 0 and 4..7 team 1. Poses are (x, y, theta) in the field frame.
All functions are pure and unbatched over matches (they handle the 8 robots at once).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.io.walk_table import load_walk_table
from aibojax.match.config import PerceptionConfig, RobotConfig
from aibojax.strategy import behaviors as bh
from aibojax.types import Command

NUM_ROBOTS = 8
CHIN_OFFSET = 0.13  # m, ball centre ahead of the robot centre when held
# The body the ball bounces off is narrower than the robot-robot collision disc, so a
# ball under the chin does not touch it.
BALL_CONTACT_RADIUS = 0.085  # m
# A blocking goalie drops with its front legs spread sideways: its body becomes a bar
# across its heading (a capsule of this half-length about its centre, of the body's
# radius), about 0.5 m wide.
BLOCK_HALF_SPAN = 0.17  # m
# A dribbler keeps the ball only while no opponent is this close to the ball (contest).
CONTEST_REACH = 0.2  # m
# Walk-table entries that set a speed limit: within this angle of the axis (rad), and
# falling in at most this fraction of worlds (a walk that falls is not one to plan with).
WALK_AXIS_TOLERANCE = float(np.deg2rad(15.0))
WALK_MAX_FALL_RATE = 0.2


def _object_robot_ids() -> np.ndarray:
    """(8, 7) global ids of each robot's teammates (3, increasing) and opponents (4)."""
    rows = []
    for g in range(NUM_ROBOTS):
        team, own = divmod(g, 4)
        mates = [team * 4 + j for j in range(4) if j != own]
        rows.append(mates + [(1 - team) * 4 + j for j in range(4)])
    return np.asarray(rows, np.int32)


OBJECT_ROBOT_IDS = _object_robot_ids()


def object_positions(poses: jax.Array, ball_xy: jax.Array, field: fieldlib.Field
                     ) -> jax.Array:
    """(8, NUM_SLOTS, 2) true field positions of every world-model slot, per robot."""
    landmarks = jnp.concatenate([fieldlib.goal_centres(field), fieldlib.beacon_positions(field)])
    per_robot = jnp.concatenate([
        jnp.broadcast_to(ball_xy, (NUM_ROBOTS, 1, 2)),
        jnp.broadcast_to(landmarks, (NUM_ROBOTS,) + landmarks.shape),
        poses[OBJECT_ROBOT_IDS, :2],
    ], axis=1)
    return per_robot


def camera_percepts(detect_u: jax.Array, polar_noise: jax.Array, pose: jax.Array,
                    pan: jax.Array, objects: jax.Array, cfg: PerceptionConfig,
                    on: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """One robot's view: (rel (S, 2) noisy robot-frame positions, seen (S,) bool,
    reliability (S,)). An object is seen when inside the field of view about the head
    pan, within its range, detected (probability ``detect_prob``) and the robot is on.
    ``detect_u`` (S,) uniform and ``polar_noise`` (S, 2) standard normal draws."""
    s = objects.shape[0]
    rel = wmlib.to_robot(pose, objects)
    dist = jnp.linalg.norm(rel, axis=-1)
    bearing = jnp.arctan2(rel[:, 1], rel[:, 0])
    half_fov = jnp.deg2rad(cfg.fov_deg) / 2
    in_fov = jnp.abs(bh.wrap_angle(bearing - pan)) <= half_fov
    max_range = jnp.full(s, cfg.robot_range).at[wmlib.BALL].set(cfg.ball_range)
    max_range = max_range.at[wmlib.GOALS].set(cfg.landmark_range).at[wmlib.BEACONS].set(
        cfg.landmark_range)
    detected = detect_u < cfg.detect_prob
    seen = in_fov & (dist <= max_range) & detected & on
    d_noisy = dist * (1 + cfg.range_noise * polar_noise[:, 0])
    b_noisy = bearing + jnp.deg2rad(cfg.bearing_noise_deg) * polar_noise[:, 1]
    noisy = jnp.stack([d_noisy * jnp.cos(b_noisy), d_noisy * jnp.sin(b_noisy)], axis=-1)
    reliability = 0.9 * (1 - 0.5 * jnp.clip(dist / max_range, 0.0, 1.0))
    return noisy, seen, reliability


def walk_limits(cfg: RobotConfig) -> tuple[float, float, float, float]:
    """(forward, backward, side, turn) speed limits in m/s and rad/s.

    With ``cfg.walk_table`` set, each of the first three is the best measured mean speed
    (``speed_mean``) among the table's entries that walk within ``WALK_AXIS_TOLERANCE``
    of straight ahead, straight back or sideways, and whose robots fell in at most
    ``WALK_MAX_FALL_RATE`` of the worlds. An entry walks along ``theta``, turned by pi
    when its ``direction`` is "backward" (as ``aibojax.sim.walk_env`` commands it). A
    direction the table does not cover, and the turn rate (walk tables measure no
    turning), keep the config's values.
    """
    limits = [cfg.forward_speed, cfg.backward_speed, cfg.side_speed]
    if cfg.walk_table is None:
        return (*limits, cfg.turn_rate)
    table = load_walk_table(cfg.walk_table)  # RobotConfig checked that it loads
    heading = np.abs(np.angle(np.exp(1j * (
        np.asarray(table.theta) + np.pi * (np.asarray(table.direction) == "backward")))))
    usable = (np.asarray(table.fall_rate) <= WALK_MAX_FALL_RATE) & (
        np.asarray(table.speed_mean) > 0)
    for i, axis in enumerate((0.0, np.pi, np.pi / 2)):
        near = usable & (np.abs(heading - axis) <= WALK_AXIS_TOLERANCE)
        if near.any():
            limits[i] = float(np.max(np.asarray(table.speed_mean)[near]))
    return (*limits, cfg.turn_rate)


def body_velocity(cmd: Command, limits: tuple[float, float, float, float],
                  holding: jax.Array, dribble_factor: float, shared_turn_budget: bool = False,
                  gain: tuple | None = None) -> tuple[jax.Array, jax.Array]:
    """Commanded robot-frame velocity (2,) m/s and turn rate () rad/s within the walk's
    limits ``(forward, backward, side, turn)``: the speed bound in a direction lies on the
    ellipse through the forward (or backward) and the side speed.

    ``gain`` (the calibration's walk response; replaces the shared budget): (turn (K,)
    |turn| fractions, speed (K,), yaw (K,)) measured while walking at full speed and
    turning by that fraction, interpolated linearly in |turn|; the walked speed is the
    bound times the speed fraction times the speed gain, the turn rate the turn fraction
    times the limit times a yaw gain that goes from 1 turning in place to the measured
    one at full speed, linearly in the speed fraction. Without it and with
    ``shared_turn_budget`` both fractions are scaled down together until they sum to at
    most 1 (walking while turning is slower, as in physics)."""
    fwd, back, side, turn = limits
    c, s = jnp.cos(cmd.direction), jnp.sin(cmd.direction)
    vx_max = jnp.where(c >= 0, fwd, back)
    top = 1.0 / jnp.sqrt((c / vx_max) ** 2 + (s / side) ** 2)
    frac = jnp.clip(cmd.speed, 0.0, 1.0)
    turn_frac = jnp.clip(cmd.turn, -1.0, 1.0)
    if gain is not None:
        at, speed_gain, yaw_gain = (jnp.asarray(g, jnp.float32) for g in gain)
        t = jnp.abs(turn_frac)
        frac = frac * jnp.interp(t, at, speed_gain)
        turn_frac = turn_frac * (1.0 + jnp.clip(cmd.speed, 0.0, 1.0)
                                 * (jnp.interp(t, at, yaw_gain) - 1.0))
    elif shared_turn_budget:
        scale = 1.0 / jnp.maximum(1.0, frac + jnp.abs(turn_frac))
        frac, turn_frac = frac * scale, turn_frac * scale
    speed = frac * top * jnp.where(holding, dribble_factor, 1.0)
    return jnp.stack([c, s]) * speed, turn_frac * turn


def start_up(walked: jax.Array, target: jax.Array, moving: jax.Array, dt: float,
             tau_walk: float, tau_turn: float) -> tuple[jax.Array, jax.Array]:
    """The walk's start-up: the robot-frame velocity (vx, vy m/s, yaw rate rad/s) follows
    the commanded one with a first-order lag (time constants ``tau_walk``, ``tau_turn``
    s; 0: at once), exactly for a command held over the tick. walked, target (8, 3),
    moving (8,) bool (a robot not walking stops at once). Returns (mean velocity over
    the tick, velocity at its end), each (8, 3)."""
    tau = jnp.asarray([tau_walk, tau_walk, tau_turn], jnp.float32)
    decay = jnp.where(tau > 0, jnp.exp(-dt / jnp.maximum(tau, 1e-9)), 0.0)
    lag = jnp.where(tau > 0, tau / dt * (1.0 - decay), 0.0)
    gap = walked - target
    mean, end = target + gap * lag, target + gap * decay
    keep = moving[:, None]
    return jnp.where(keep, mean, 0.0), jnp.where(keep, end, 0.0)


def move_robots(noise: jax.Array, poses: jax.Array, v_body: jax.Array,
                omega: jax.Array, moving: jax.Array, dt: float, cfg: RobotConfig,
                field: fieldlib.Field) -> tuple[jax.Array, jax.Array]:
    """Walk all robots one tick with motion noise, separate overlapping robots and keep
    them on the carpet. noise (8, 5) standard normal; v_body (8, 2), omega (8,), moving
    (8,) bool. Returns (poses (8, 3), field-frame velocities (8, 2))."""
    v = v_body * (1 + cfg.noise_rel * noise[:, :2]) + cfg.noise_abs * noise[:, 2:4]
    w = omega + cfg.turn_noise * noise[:, 4]
    v = jnp.where(moving[:, None], v, 0.0)
    w = jnp.where(moving, w, 0.0)
    mid = poses[:, 2] + 0.5 * w * dt
    c, s = jnp.cos(mid), jnp.sin(mid)
    v_field = jnp.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=-1)
    xy = poses[:, :2] + v_field * dt
    # One pass of pairwise separation: each robot of an overlapping pair moves half-way.
    d = xy[:, None, :] - xy[None, :, :]
    dist = jnp.linalg.norm(d, axis=-1) + jnp.eye(NUM_ROBOTS)
    overlap = jnp.clip(2 * cfg.radius - dist, 0.0, None) * (1 - jnp.eye(NUM_ROBOTS))
    xy = xy + jnp.sum(0.5 * overlap[..., None] * d / dist[..., None], axis=1)
    bound = jnp.array([field.carpet_length / 2, field.carpet_width / 2]) - cfg.radius
    xy = jnp.clip(xy, -bound, bound)
    theta = bh.wrap_angle(poses[:, 2] + w * dt)
    return jnp.concatenate([xy, theta[:, None]], axis=1), v_field


def chin_point(pose: jax.Array) -> jax.Array:
    """(..., 2) where a held ball sits, for poses (..., 3)."""
    return pose[..., :2] + CHIN_OFFSET * jnp.stack([jnp.cos(pose[..., 2]),
                                                     jnp.sin(pose[..., 2])], axis=-1)


def ball_in_chin(poses: jax.Array, ball_xy: jax.Array) -> jax.Array:
    """(8,) bool: the true ball is under each robot's chin."""
    rel = jax.vmap(wmlib.to_robot, in_axes=(0, None))(poses, ball_xy)
    return jax.vmap(bh.holds_ball, in_axes=(0, None))(rel, jnp.asarray(True))


# How far the true ball may lie from the approach kick's spot (``behaviors.KICK_SPOT``),
# along and across the heading (m), for the forward kick to meet it: the physics sweep
# behind the spot still sends it off 2 cm along or across (turned about 18 degrees a cm
# across).
SPOT_REACH = (0.03, 0.025)


def ball_in_reach(poses: jax.Array, ball_xy: jax.Array, kick: jax.Array) -> jax.Array:
    """(8,) bool: the true ball is where each robot's kick ``kick`` (8,) int32 meets it:
    under the chin (every kick), or for the forward kick near the approach-and-kick
    play's spot (``behaviors.KICK_SPOT``, beside the chin box)."""
    rel = jax.vmap(wmlib.to_robot, in_axes=(0, None))(poses, ball_xy)
    off = jnp.abs(rel - bh.KICK_SPOT)  # (8, 2)
    at_spot = (kick == bh.STRAIGHT) & (off[:, 0] <= SPOT_REACH[0]) & (off[:, 1] <= SPOT_REACH[1])
    return ball_in_chin(poses, ball_xy) | at_spot


def first_true(mask: jax.Array, priority: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(any, index) of the entry of ``mask`` with the lowest ``priority``."""
    idx = jnp.argmin(jnp.where(mask, priority, jnp.inf))
    return jnp.any(mask), idx


def push_ball(ball_xy: jax.Array, ball_vel: jax.Array, poses: jax.Array,
              robot_vel: jax.Array, ball_radius: float, restitution: float,
              half_span=0.0) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The nearest robot overlapping the ball pushes it out of its body and the ball
    bounces off it. A body is a disc of ``BALL_CONTACT_RADIUS``, stretched into a capsule
    across the robot's heading by ``half_span`` () or (8,) m (a blocking goalie).
    Returns (ball_xy, ball_vel, toucher index or -1)."""
    across = jnp.stack([-jnp.sin(poses[:, 2]), jnp.cos(poses[:, 2])], axis=-1)
    rel = ball_xy - poses[:, :2]
    span = jnp.broadcast_to(jnp.asarray(half_span, jnp.float32), poses.shape[:1])
    along = jnp.clip(jnp.sum(rel * across, axis=-1), -span, span)
    nearest = poses[:, :2] + along[:, None] * across  # closest point of each body's axis
    d = ball_xy - nearest
    dist = jnp.linalg.norm(d, axis=-1)
    reach = BALL_CONTACT_RADIUS + ball_radius
    hit, k = first_true(dist < reach, dist)
    n = d[k] / jnp.maximum(dist[k], 1e-9)
    rel_v = ball_vel - robot_vel[k]
    vn = jnp.dot(rel_v, n)
    new_vel = jnp.where(vn < 0, ball_vel - (1 + restitution) * vn * n, ball_vel)
    return (jnp.where(hit, nearest[k] + n * reach, ball_xy),
            jnp.where(hit, new_vel, ball_vel), jnp.where(hit, k, -1).astype(jnp.int32))
