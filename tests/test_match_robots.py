"""Abstract robots of the match: walk-speed limits from a walk table (and the defaults
without one), the speed ellipse, motion noise against its closed-form spread, and the
camera's field of view, ranges and detection rate against binomial bounds."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

from aibojax import field as fieldlib
from aibojax.belief import model as wmlib
from aibojax.config import ConfigError, load_config
from aibojax.io.walk_table import WalkTable, config_hash, write_walk_table
from aibojax.match import robots as rb
from aibojax.match.config import MatchJobConfig, PerceptionConfig, RobotConfig
from aibojax.strategy import behaviors as bh
from aibojax.types import Command

F = fieldlib.DEFAULT_FIELD
PI32 = float(np.float32(np.pi))

# (theta rad, direction, speed_mean m/s, fall_rate): which entry sets which limit.
ENTRIES = [
    (0.0, "forward", 0.25, 0.0),
    (0.1, "forward", 0.27, 0.05),  # 5.7 deg off straight ahead: the forward limit
    (0.35, "forward", 0.50, 0.0),  # 20 deg off: too far from any axis
    (0.0, "forward", 0.40, 0.5),  # falls too often
    (0.0, "backward", 0.18, 0.0),
    (PI32, "forward", 0.19, 0.0),  # walks backward too: the backward limit
    (np.pi / 2, "backward", 0.15, 0.0),  # heading -90 deg: the side limit
    (-np.pi / 2, "forward", 0.12, 0.0),
    (np.pi / 2, "forward", -0.05, 0.0),  # made no progress
]


def _table(entries) -> WalkTable:
    n = len(entries)
    col = lambda k: np.asarray([e[k] for e in entries])  # noqa: E731
    return WalkTable(
        param_names=("period",), param_units=("s",),
        walk_type=np.array([f"walk{i}" for i in range(n)]),  # one cell each
        theta=col(0).astype(np.float64), direction=col(1), params=np.full((n, 1), 0.5),
        speed_mean=col(2).astype(np.float64), speed_std=np.full(n, 0.01),
        drift=np.zeros(n), fall_rate=col(3).astype(np.float64),
        roll_pitch_rms=np.full(n, 0.02), num_worlds=np.full(n, 64),
        config_hash=config_hash({"test": 1}), created="2026-12-14T08:00:00+00:00")


def test_walk_limits_come_from_the_walk_table(tmp_path):
    path = tmp_path / "walk_table.json"
    write_walk_table(path, _table(ENTRIES))
    cfg = RobotConfig(walk_table=str(path), turn_rate=1.5)
    np.testing.assert_allclose(rb.walk_limits(cfg), (0.27, 0.19, 0.15, 1.5), rtol=1e-12)
    # A table covering only straight ahead leaves the other limits at the defaults.
    write_walk_table(path, _table(ENTRIES[:2]))
    np.testing.assert_allclose(rb.walk_limits(cfg), (0.27, cfg.backward_speed,
                                                     cfg.side_speed, 1.5), rtol=1e-12)
    assert rb.walk_limits(RobotConfig()) == (0.30, 0.20, 0.20, 2.0)


def test_walk_table_errors_name_the_config_key(tmp_path):
    def load(path):
        return load_config(MatchJobConfig, None, [f"match.robot.walk_table={path}"])

    with pytest.raises(ConfigError, match=r"match\.robot\.walk_table.*missing\.json"):
        load(tmp_path / "missing.json")
    path = tmp_path / "walk_table.json"
    write_walk_table(path, _table(ENTRIES))
    assert load(path).match.robot.walk_table == str(path)
    path.write_text(path.read_text().replace("0.27", "0.28"))  # checksum no longer fits
    with pytest.raises(ConfigError, match=r"match\.robot\.walk_table.*checksum"):
        load(path)


def test_speed_bound_lies_on_the_walk_ellipse():
    limits = (0.3, 0.2, 0.15, 2.0)
    directions = jnp.linspace(-np.pi, np.pi, 37)
    cmd = Command(direction=directions, speed=jnp.full(37, 1.0), turn=jnp.full(37, -3.0),
                     owns_ball=jnp.zeros(37, bool), head_pan=jnp.zeros(37),
                     kick=jnp.full(37, bh.NO_KICK), kick_angle=jnp.zeros(37),
                     role=jnp.zeros(37, jnp.int32), looking=jnp.zeros(37, bool))
    v, w = jax.vmap(rb.body_velocity, in_axes=(0, None, None, None))(
        cmd, limits, jnp.asarray(False), 0.7)
    v = np.asarray(v)
    vx_max = np.where(v[:, 0] >= 0, 0.3, 0.2)
    np.testing.assert_allclose((v[:, 0] / vx_max) ** 2 + (v[:, 1] / 0.15) ** 2, 1.0,
                               atol=1e-5)
    np.testing.assert_allclose(np.arctan2(v[:, 1], v[:, 0]), np.angle(np.exp(
        1j * np.asarray(directions))), atol=1e-5)
    np.testing.assert_allclose(np.asarray(w), -2.0)  # the turn command saturates
    held, _ = rb.body_velocity(jax.tree.map(lambda x: x[18], cmd), limits,
                               jnp.asarray(True), 0.7)  # direction 0 while dribbling
    np.testing.assert_allclose(np.asarray(held), [0.7 * 0.3, 0.0], atol=1e-6)


def _walk_commands(direction, speed, turn) -> Command:
    n = len(direction)
    return Command(direction=jnp.asarray(direction, jnp.float32),
                   speed=jnp.asarray(speed, jnp.float32), turn=jnp.asarray(turn, jnp.float32),
                   owns_ball=jnp.zeros(n, bool), head_pan=jnp.zeros(n),
                   kick=jnp.full(n, bh.NO_KICK), kick_angle=jnp.zeros(n),
                   role=jnp.zeros(n, jnp.int32), looking=jnp.zeros(n, bool))


def test_walk_response_gain_interpolates_in_turn_and_speed():
    limits = (0.5, 0.4, 0.3, 5.0)
    gain = ((0.0, 0.5, 1.0), (0.8, 0.3, 0.5), (0.2, 0.1, 0.4))
    turn = np.array([0.0, 0.25, -0.5, 0.8, 1.0, -1.0, 0.5, 0.5])
    speed = np.array([1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0, 0.4])
    direction = np.array([0.0, 0.0, np.pi, np.pi / 2, 0.3, 0.0, 0.0, 0.0])
    v, w = jax.vmap(rb.body_velocity, in_axes=(0, None, None, None, None, None))(
        _walk_commands(direction, speed, turn), limits, jnp.asarray(False), 0.7, True, gain)
    c, s = np.cos(direction), np.sin(direction)
    top = 1 / np.hypot(c / np.where(c >= 0, 0.5, 0.4), s / 0.3)
    speed_gain = np.interp(np.abs(turn), gain[0], gain[1])
    yaw_gain = 1 + speed * (np.interp(np.abs(turn), gain[0], gain[2]) - 1)
    np.testing.assert_allclose(np.hypot(*np.asarray(v).T), top * speed * speed_gain, atol=1e-6)
    np.testing.assert_allclose(np.asarray(w), turn * 5.0 * yaw_gain, atol=1e-5)
    # turning in place: the full turn rate, whatever the gain at full speed
    assert float(w[6]) == pytest.approx(2.5)


def test_start_up_follows_a_first_order_lag():
    dt, tau_walk, tau_turn, ticks = 0.1, 0.2, 0.35, 12
    target = jnp.tile(jnp.array([[0.5, -0.1, 2.0]]), (8, 1))
    moving = jnp.arange(8) < 7
    walked, path = jnp.zeros((8, 3)), np.zeros((8, 3))
    for _ in range(ticks):
        mean, walked = rb.start_up(walked, target, moving, dt, tau_walk, tau_turn)
        path += np.asarray(mean) * dt
    t = ticks * dt
    tau = np.array([tau_walk, tau_walk, tau_turn])
    want = np.asarray(target[0]) * (t - tau * (1 - np.exp(-t / tau)))  # closed form
    np.testing.assert_allclose(path[:7], np.broadcast_to(want, (7, 3)), rtol=1e-5)
    np.testing.assert_allclose(np.asarray(walked[0]),
                               np.asarray(target[0]) * (1 - np.exp(-t / tau)), rtol=1e-5)
    np.testing.assert_array_equal(path[7], 0.0)  # a robot not walking stands
    mean, walked = rb.start_up(jnp.zeros((8, 3)), target, moving, dt, 0.0, 0.0)
    np.testing.assert_allclose(np.asarray(mean[:7]), np.asarray(target[:7]))  # no lag


def test_motion_noise_has_its_closed_form_spread():
    cfg = RobotConfig(noise_rel=0.1, noise_abs=0.02, turn_noise=0.1)
    dt, n = 0.1, 4000
    poses = jnp.asarray(np.stack([np.linspace(-2, 2, 8), np.zeros(8), np.zeros(8)], 1))
    v_body = jnp.tile(jnp.array([[0.3, 0.0]]), (8, 1))
    moving = jnp.arange(8) < 7  # robot 7 stands still whatever the noise

    @jax.jit
    def one(noise):
        return rb.move_robots(noise, poses, v_body, jnp.zeros(8), moving, dt, cfg, F)[0]

    out = np.asarray(jax.vmap(one)(jax.random.normal(jax.random.key(0), (n, 8, 5))))
    dx = (out[:, :7, 0] - np.asarray(poses[:7, 0])) / dt
    dth = out[:, :7, 2] / dt
    # vx = 0.3 (1 + 0.1 n0) + 0.02 n2: mean 0.3, std hypot(0.03, 0.02) (small heading
    # noise turns a little of it into y: a second-order effect below the tolerance).
    np.testing.assert_allclose(dx.mean(), 0.3, atol=4 * np.hypot(0.03, 0.02) / np.sqrt(7 * n))
    np.testing.assert_allclose(dx.std(), np.hypot(0.03, 0.02), rtol=0.03)
    np.testing.assert_allclose(dth.std(), 0.1, rtol=0.03)
    np.testing.assert_array_equal(out[:, 7], np.broadcast_to(np.asarray(poses[7]), (n, 3)))


def test_camera_sees_inside_its_field_of_view_and_range_only():
    cfg = PerceptionConfig(detect_prob=0.9, range_noise=0.0, bearing_noise_deg=0.0)
    pose = jnp.array([0.0, 0.0, 0.3])
    half_fov = np.deg2rad(cfg.fov_deg) / 2
    # Ball straight ahead at 2 m; a teammate just inside the view's edge at 1 m, one just
    # outside, and one inside the view but beyond the robots' range.
    rng = [2.0, 1.0, 1.0, cfg.robot_range + 0.1]
    bearing = [0.0, half_fov - 0.01, half_fov + 0.01, 0.0]
    objects = np.zeros((wmlib.NUM_SLOTS, 2))
    slots = [wmlib.BALL] + [wmlib.MATES.start + k for k in range(3)]
    for s, r, b in zip(slots, rng, bearing, strict=True):
        objects[s] = r * np.array([np.cos(0.3 + b), np.sin(0.3 + b)])
    n = 4000
    u = jax.random.uniform(jax.random.key(1), (n, wmlib.NUM_SLOTS))
    rel, seen, _ = jax.jit(jax.vmap(rb.camera_percepts, in_axes=(0, None, None, None, None,
                                                                 None, None)),
                           static_argnums=5)(u, jnp.zeros((wmlib.NUM_SLOTS, 2)), pose,
                                             jnp.float32(0.0), jnp.asarray(objects), cfg,
                                             jnp.asarray(True))
    seen = np.asarray(seen)
    assert not seen[:, slots[2]].any() and not seen[:, slots[3]].any()
    for s in slots[:2]:  # detected with probability 0.9
        lo, hi = stats.binom.interval(1 - 1e-6, n, 0.9)
        assert lo <= seen[:, s].sum() <= hi
    np.testing.assert_allclose(np.asarray(rel[0, wmlib.BALL]), [2.0, 0.0], atol=1e-5)
    off = dataclasses.replace(cfg, detect_prob=1.0)
    _, seen_off, _ = rb.camera_percepts(u[0], jnp.zeros((wmlib.NUM_SLOTS, 2)), pose,
                                        jnp.float32(0.0), jnp.asarray(objects), off,
                                        jnp.asarray(False))
    assert not np.asarray(seen_off).any()  # a switched-off robot sees nothing
