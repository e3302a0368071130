"""World model: frame conversions against NumPy rotation matrices, reliability decay (the
10 s ball rule), and integration of percepts and messages."""

import chex
import jax
import jax.numpy as jnp
import numpy as np

from aibojax.belief import model as wmlib
from aibojax.comm.message import Inbox, empty_message
from aibojax.types import BeliefInput

# One compiled update for every test here; it must not retrace across them.
integrate = jax.jit(chex.assert_max_traces(wmlib.integrate, n=1))
# ... and one for percepts with odometry (another pytree structure).
integrate_odometry = jax.jit(wmlib.integrate)


def _inbox(**ball):
    m = jax.tree.map(lambda x: jnp.stack([x] * 3), empty_message())
    m = m.replace(**{k: jnp.asarray(v, getattr(m, k).dtype) for k, v in ball.items()})
    return Inbox(messages=m, received=jnp.array([True, False, False]),
                 mate_dead=jnp.zeros(3, bool))


def _percepts(t, pose, seen_ball_rel=None, r=0.9):
    rel = jnp.zeros((wmlib.NUM_SLOTS, 2))
    seen = jnp.zeros(wmlib.NUM_SLOTS, bool)
    if seen_ball_rel is not None:
        rel = rel.at[wmlib.BALL].set(jnp.asarray(seen_ball_rel))
        seen = seen.at[wmlib.BALL].set(True)
    return BeliefInput(time=jnp.float32(t), pose=jnp.asarray(pose, jnp.float32),
                          pose_reliability=jnp.float32(0.9), rel=rel, seen=seen,
                          reliability=jnp.full(wmlib.NUM_SLOTS, r))


def test_frames_match_rotation_matrix():
    rng = np.random.default_rng(0)
    pose = np.array([0.7, -1.2, 2.1])
    pts = rng.normal(size=(6, 2))
    rot = np.array([[np.cos(pose[2]), -np.sin(pose[2])], [np.sin(pose[2]), np.cos(pose[2])]])
    want = pts @ rot.T + pose[:2]
    got = wmlib.to_field(jnp.asarray(pose), jnp.asarray(pts))
    np.testing.assert_allclose(np.asarray(got), want, atol=1e-5)
    np.testing.assert_allclose(np.asarray(wmlib.to_robot(jnp.asarray(pose), got)), pts,
                               atol=1e-5)


def test_reliability_decays_and_ball_unused_after_10_s():
    wm = wmlib.init_world_model()
    wm = integrate(wm, _percepts(2.0, [0, 0, 0], [1.0, 0.0], r=0.9), _inbox())
    r = [float(wmlib.reliability(wm, jnp.float32(t))[wmlib.BALL]) for t in (2.0, 7.0, 11.9)]
    np.testing.assert_allclose(r, [0.9, 0.45, 0.009], atol=1e-5)
    assert bool(wmlib.usable(wm, jnp.float32(11.9))[wmlib.BALL])
    assert not bool(wmlib.usable(wm, jnp.float32(12.0))[wmlib.BALL])  # seen 10 s ago
    assert not bool(wmlib.usable(wm, jnp.float32(20.0))[wmlib.BALL])
    # The decay is monotone and ages keep counting after later cycles without a sighting.
    later = integrate(wm, _percepts(9.0, [0, 0, 0]), _inbox())
    assert float(wmlib.reliability(later)[wmlib.BALL]) == float(
        wmlib.reliability(wm, jnp.float32(9.0))[wmlib.BALL])


def test_percept_goes_to_field_frame_and_velocity_is_estimated():
    wm = wmlib.init_world_model()
    pose = [1.0, 0.5, np.pi / 2]
    wm = integrate(wm, _percepts(0.0, pose, [1.0, 0.0]), _inbox())
    np.testing.assert_allclose(np.asarray(wm.abs[wmlib.BALL]), [1.0, 1.5], atol=1e-5)
    wm = integrate(wm, _percepts(0.1, pose, [1.1, 0.0]), _inbox())
    np.testing.assert_allclose(np.asarray(wm.abs[wmlib.BALL]), [1.0, 1.6], atol=1e-5)
    # 0.1 m in 0.1 s along +y, low-passed with gain 0.5 from rest.
    np.testing.assert_allclose(np.asarray(wm.vel[wmlib.BALL]), [0.0, 0.5], atol=1e-4)
    # Unseen landmarks keep their constant absolute position; their relative one follows.
    yellow = np.asarray(wm.abs[1])
    np.testing.assert_allclose(np.asarray(wm.rel[1]),
                               np.asarray(wmlib.to_robot(jnp.asarray(pose), yellow)),
                               atol=1e-5)


def test_message_fills_an_unreliable_ball_but_not_a_fresh_one():
    wm = wmlib.init_world_model()
    msg_ball = dict(ball_xy=jnp.array([[2.0, -1.0]] * 3), ball_vel=jnp.array([[0.3, 0.0]] * 3),
                    ball_reliability=jnp.full(3, 0.9), ball_time=jnp.full(3, 4.9),
                    pose=jnp.array([[1.0, 1.0, 0.0]] * 3), pose_reliability=jnp.full(3, 0.7),
                    sent_time=jnp.full(3, 5.0), role=jnp.array([2, 0, 0]))
    got = integrate(wm, _percepts(5.0, [0.0, 0.0, np.pi]), _inbox(**msg_ball))
    np.testing.assert_allclose(np.asarray(got.abs[wmlib.BALL]), [2.0, -1.0])
    np.testing.assert_allclose(np.asarray(got.rel[wmlib.BALL]), [-2.0, 1.0], atol=1e-5)
    np.testing.assert_allclose(np.asarray(got.vel[wmlib.BALL]), [0.3, 0.0])
    want_r = 0.9 * wmlib.MESSAGE_BELIEF * (1 - 0.1 / 10.0)
    np.testing.assert_allclose(float(wmlib.reliability(got)[wmlib.BALL]), want_r, rtol=1e-5)
    np.testing.assert_allclose(np.asarray(got.abs[wmlib.MATES][0]), [1.0, 1.0])
    assert int(got.mate_role[0]) == 2
    # Only teammate 0 was received: the other mate slots stay unknown.
    assert not np.asarray(wmlib.usable(got)[wmlib.MATES][1:]).any()

    seen = integrate(wm, _percepts(4.95, [0, 0, 0], [0.5, 0.0]), _inbox())
    got = integrate(seen, _percepts(5.0, [0, 0, 0]), _inbox(**msg_ball))
    np.testing.assert_allclose(np.asarray(got.abs[wmlib.BALL]), [0.5, 0.0])  # own eyes win
    # A dead teammate's message is ignored.
    dead = Inbox(messages=_inbox(**msg_ball).messages, received=jnp.ones(3, bool),
                 mate_dead=jnp.ones(3, bool))
    got = integrate(wm, _percepts(5.0, [0, 0, 0]), dead)
    assert not bool(wmlib.usable(got)[wmlib.BALL])


def test_integrate_vmaps_over_robots():
    wms = jax.tree.map(lambda x: jnp.stack([x] * 4), wmlib.init_world_model())
    per = jax.tree.map(lambda x: jnp.stack([x] * 4), _percepts(1.0, [0, 0, 0], [1.0, 0.0]))
    inb = jax.tree.map(lambda x: jnp.stack([x] * 4), _inbox())
    out = jax.jit(jax.vmap(wmlib.integrate))(wms, per, inb)
    chex.assert_shape(out.abs, (4, wmlib.NUM_SLOTS, 2))
    chex.assert_tree_all_finite(out)


def _rot(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def _jumped(rng, estimate, odo):
    """A pose estimate (3,) that jumps: anywhere, its heading turned by the odometry's
    turn plus 0.2 to 3 rad either way (more than ``TURN_JUMP``)."""
    jump = rng.uniform(0.2, 3.0) * rng.choice([-1.0, 1.0])
    assert abs(jump) > wmlib.TURN_JUMP
    return np.r_[rng.normal(size=2), estimate[2] + odo[2] + jump]


def _walk_with_jumping_estimate(step, wm, rng, estimate, frames=20):
    """``frames`` camera frames from t = 1 s of a random walk read by the odometry, the
    pose estimate jumping every frame (``_jumped``): (the world model, the true motion
    (3,) chained in the frame of the start)."""
    pose, t = np.zeros(3), 1.0
    for _ in range(frames):
        odo = rng.normal([0.01, 0.0, 0.0], [0.01, 0.005, 0.05])
        pose = np.r_[pose[:2] + _rot(pose[2]) @ odo[:2], pose[2] + odo[2]]
        t += 1.0 / 30.0
        estimate = _jumped(rng, estimate, odo)
        per = _percepts(t, estimate).replace(odometry=jnp.asarray(odo, jnp.float32))
        wm = step(wm, per, _inbox())
    return wm, pose


def test_goal_memory_is_carried_on_odometry_and_on_the_pose_without_it():
    """A goal seen once stays, in the robot frame, where a point fixed on the field is as
    the robot moves by its odometry (NumPy: the motion chained in the field frame), the
    pose estimate jumping every frame; with no odometry it follows the pose estimate's
    change. ``seen_goal`` is fresh for
    ``max_age`` s after the sighting."""
    rng = np.random.default_rng(3)
    step = integrate_odometry
    seen_rel = np.array([2.0, 0.5])
    first = _percepts(1.0, [0.3, -0.2, 0.4])
    first = first.replace(rel=first.rel.at[wmlib.GOALS.start + 1].set(jnp.asarray(seen_rel)),
                          seen=first.seen.at[wmlib.GOALS.start + 1].set(True),
                          odometry=jnp.zeros(3))
    wm0 = step(wmlib.init_world_model(), first, _inbox())
    goal_world = seen_rel  # frame of the sighting
    wm, pose = _walk_with_jumping_estimate(step, wm0, rng, np.asarray(first.pose))
    want = _rot(pose[2]).T @ (goal_world - pose[:2])
    rel, fresh = wmlib.seen_goal(wm, jnp.int32(1), 1.0)
    np.testing.assert_allclose(np.asarray(rel), want, atol=1e-4)
    assert bool(fresh) and not bool(wmlib.seen_goal(wm, jnp.int32(1), 0.5)[1])
    assert not bool(wmlib.seen_goal(wm, jnp.int32(0), 100.0)[1])  # yellow never seen
    # Without odometry: the change of the pose estimate, from the sighting's pose.
    later = np.array([1.1, 0.4, -0.8])
    wm = integrate(wm0, _percepts(1.5, later), _inbox())
    field_xy = np.array([0.3, -0.2]) + _rot(0.4) @ seen_rel
    np.testing.assert_allclose(np.asarray(wm.goal_seen[1]),
                               _rot(later[2]).T @ (field_xy - later[:2]), atol=1e-5)


def test_unseen_ball_is_carried_on_odometry_not_on_the_pose():
    """A ball seen once and then out of view stays, in the robot frame, where a point
    fixed on the field is as the robot moves by its odometry (NumPy: the motion chained
    in the field frame), whatever the pose estimate does meanwhile (here it jumps at
    random every frame, its heading more than ``TURN_JUMP`` off the odometry's turn);
    its field-frame position stays where it was seen."""
    rng = np.random.default_rng(5)
    seen_rel = np.array([0.4, -0.1])
    first = _percepts(1.0, [0.3, -0.2, 0.4], seen_ball_rel=seen_rel).replace(
        odometry=jnp.zeros(3))
    wm = integrate_odometry(wmlib.init_world_model(), first, _inbox())
    seen_xy = np.asarray(wm.abs[wmlib.BALL])
    # the robot's motion since, in the sighting's frame
    wm, pose = _walk_with_jumping_estimate(integrate_odometry, wm, rng, np.asarray(first.pose))
    np.testing.assert_allclose(np.asarray(wm.rel[wmlib.BALL]),
                               _rot(pose[2]).T @ (seen_rel - pose[:2]), atol=1e-4)
    np.testing.assert_allclose(np.asarray(wm.abs[wmlib.BALL]), seen_xy, atol=1e-6)


def test_unseen_ball_turns_with_the_estimate_where_the_odometry_misreads_turns():
    """A robot walking round in a curve, its leg odometry reading half of each turn
    (plus noise), and a pose estimate that follows the true motion (corrected by what it
    sees, 0.01 rad a frame std): the ball out of view is carried by the odometry's
    translation and the estimate's turn (NumPy: that motion chained in the field frame),
    so it stays where the true ball is within 1 cm. A lost robot (pose reliability 0)
    carries it on the odometry alone."""
    rng = np.random.default_rng(7)
    seen_rel = np.array([0.5, 0.2])
    start = np.array([0.3, -0.2, 0.4])
    for reliability in (0.9, 0.0):
        first = _percepts(1.0, start, seen_ball_rel=seen_rel).replace(odometry=jnp.zeros(3))
        wm = integrate_odometry(wmlib.init_world_model(), first, _inbox())
        truth, carried, estimate, t = np.zeros(3), np.zeros(3), start.copy(), 1.0
        for _ in range(30):
            true = rng.normal([0.01, 0.0, 0.03], [0.005, 0.003, 0.01])  # turning 0.9 rad/s
            odo = np.r_[true[:2], 0.5 * true[2] + rng.normal(0.0, 0.005)]
            turn = true[2] + rng.normal(0.0, 0.01)
            assert abs(turn - odo[2]) < wmlib.TURN_JUMP
            truth = np.r_[truth[:2] + _rot(truth[2]) @ true[:2], truth[2] + true[2]]
            step = np.r_[odo[:2], turn if reliability > 0 else odo[2]]
            carried = np.r_[carried[:2] + _rot(carried[2]) @ step[:2], carried[2] + step[2]]
            estimate = np.r_[estimate[:2] + _rot(estimate[2]) @ odo[:2], estimate[2] + turn]
            t += 1.0 / 30.0
            per = _percepts(t, estimate).replace(odometry=jnp.asarray(odo, jnp.float32),
                                                 pose_reliability=jnp.float32(reliability))
            wm = integrate_odometry(wm, per, _inbox())
        got = np.asarray(wm.rel[wmlib.BALL])
        np.testing.assert_allclose(got, _rot(carried[2]).T @ (seen_rel - carried[:2]),
                                   atol=1e-3)
        true_rel = _rot(truth[2]).T @ (seen_rel - truth[:2])
        if reliability > 0:
            assert np.linalg.norm(got - true_rel) < 0.01, (got, true_rel)
        else:
            assert np.linalg.norm(got - true_rel) > 0.05, (got, true_rel)
