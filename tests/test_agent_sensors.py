"""The robot's own camera pose (joints + gravity) against MuJoCo's camera, and the
synthetic camera drawn from a physics state against the true projection of the ball."""

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from aibojax.agent.sensors import camera_in_robot_frame, level_from_body
from aibojax.sim import physics
from aibojax.sim.robot_sensors import RobotIndex, camera_scene, proprioception
from aibojax.vision import camera, render


def _rot_error_deg(a, b):
    c = (np.trace(np.asarray(a)[:3, :3].T @ np.asarray(b)[:3, :3]) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


@pytest.fixture(scope="module")
def tilted_states():
    """C MuJoCo states of the ERS-7 standing, with random head joints and the body
    pitched and rolled by pushing the leg targets apart."""
    model = physics.load_model("accurate")
    idx = RobotIndex.find(model)
    rng = np.random.default_rng(0)
    states = []
    for k in range(6):
        data = physics.stand_state(model)
        ctrl = data.ctrl.copy()
        ctrl[:12] += rng.normal(0, 0.12, 12) * (k > 0)
        head = [rng.uniform(-0.9, 0.0), rng.uniform(-1.2, 1.2), rng.uniform(-0.2, 0.7)]
        ctrl[12:15] = head if k > 0 else [-0.5, 0.3, 0.0]  # state 0 looks down at the carpet
        data.ctrl[:] = ctrl
        for _ in range(600):  # 1.2 s to settle
            mujoco.mj_step(model, data)
        states.append((data.qpos.copy(), data.xpos.copy(), data.xmat.copy(),
                       data.cam_xpos.copy(), data.cam_xmat.copy()))
    return idx, states


def test_level_frame_is_a_rotation_with_vertical_z():
    g = np.array([0.3, -0.2, -0.9])
    r = np.asarray(level_from_body(g))
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-6)
    np.testing.assert_allclose(r @ (-g / np.linalg.norm(g)), [0, 0, 1], atol=1e-6)


def test_camera_from_proprioception_matches_mujoco(tilted_states):
    idx, states = tilted_states
    pitched = 0
    for qpos, xpos, xmat, cam_xpos, cam_xmat in states:
        legs, head, gravity = proprioception(qpos, xmat, idx)
        pitched += abs(float(gravity[0])) > 0.02
        est = np.asarray(camera_in_robot_frame(legs, head, gravity))
        truth = np.asarray(camera_scene(xpos, xmat, cam_xpos, cam_xmat, (idx,), [0], 0,
                                        np.zeros(3)).robot_from_camera)
        # Height from the lowest paw: the paws sink into the carpet by about a millimetre.
        np.testing.assert_allclose(est[:3, 3], truth[:3, 3], atol=4e-3)
        assert _rot_error_deg(est, truth) < 0.5
    assert pitched >= 3, "the states should tilt the body"


def test_rendered_ball_lies_at_its_true_projection(tilted_states):
    idx, states = tilted_states
    qpos, xpos, xmat, cam_xpos, cam_xmat = states[0]
    scene = camera_scene(xpos, xmat, cam_xpos, cam_xmat, (idx,), [0], 0, np.zeros(3))
    pose = np.asarray(render.world_from_robot(scene.robot_pose) @ scene.robot_from_camera)
    intr = camera.ERS7
    checked = 0
    for px in [(104.0, 100.0), (70.0, 104.0), (140.0, 96.0)]:
        ray = np.asarray(camera.pixel_rays(pose, np.array([px]), intr))[0]
        assert ray[2] < 0, "the pixel should look down"
        ground = pose[:3, 3] + ray * (0.042 - pose[2, 3]) / ray[2]  # ball centre height
        frame = render.render(scene.replace(ball=ground), render.default_render_params(),
                              jax.random.key(0))
        ys, xs = np.nonzero(np.asarray(frame.truth.object_ids) == render.BALL)
        if len(xs) < 30:
            continue
        proj, front = camera.ground_to_pixel(pose, ground)
        assert bool(front)
        centroid = np.array([xs.mean() + 0.5, ys.mean() + 0.5])
        # The disc's centroid is the sphere's projected centre up to perspective and
        # pixel rounding: well under 2 px for a ball 0.5-1.5 m away.
        np.testing.assert_allclose(centroid, np.asarray(proj), atol=2.0)
        checked += 1
    assert checked >= 2


def _odometry_of(motion, lift, moving):
    """``leg_odometry`` of joint readings (IK of the stand's paws, each raised by ``lift``
    (4,) m) before and after the body moves by ``motion`` (dx, dy m, dtheta rad, in its
    frame before) over the paws not in ``moving``; those in ``moving`` move with the body."""
    from aibojax.agent.sensors import leg_odometry
    from aibojax.robot.constants import STAND_LEG_JOINTS
    from aibojax.robot.kinematics import leg_fk, leg_ik

    stand = np.stack([np.asarray(leg_fk(i, STAND_LEG_JOINTS.reshape(4, 3)[i]))
                      for i in range(4)])
    before = stand + np.array([0.0, 0.0, 1.0]) * np.asarray(lift)[:, None]
    dx, dy, dth = motion
    c, s = np.cos(dth), np.sin(dth)
    after = before.copy()  # planted paws in the new body frame: R(-dth) (p - d)
    for i in set(range(4)) - set(moving):
        p = before[i, :2] - (dx, dy)
        after[i, :2] = (c * p[0] + s * p[1], -s * p[0] + c * p[1])

    def joints(paws):
        out = [leg_ik(i, jnp.asarray(paws[i], jnp.float32)) for i in range(4)]
        assert all(bool(ok) for _, ok in out)
        return jnp.concatenate([q for q, _ in out])

    level = jnp.array([0.0, 0.0, -1.0])
    return np.asarray(leg_odometry(joints(before), level, joints(after), level))


@pytest.mark.parametrize("motion", [(0.012, 0.0, 0.0), (0.004, -0.006, 0.03),
                                    (-0.005, 0.002, -0.05)])
def test_leg_odometry_recovers_the_body_motion_over_planted_paws(motion):
    """Paws LF and RH planted on the carpet, LH and RF lifted; the body moves by
    ``motion`` (dx, dy m, dtheta rad, in its frame before): the joint angles that IK gives
    for the paws before and after, read back by ``leg_odometry``, give ``motion``."""
    got = _odometry_of(motion, [0.0, 0.02, 0.02, 0.0], moving=(1, 2))
    np.testing.assert_allclose(got, motion, atol=2e-4)


@pytest.mark.parametrize("motion", [(0.008, 0.002, 0.04), (0.006, -0.003, -0.03)])
def test_leg_odometry_stands_on_the_lower_diagonal_pair(motion):
    """The trot's stance is a diagonal pair (Impossibles 2007 report, section 6.1.1): RF
    and LH plant while LF and RH move with the body; LF, setting down, reads 3 mm lower
    than the planted paws (as a pitching body or a lagging servo makes it), so the two
    lowest paws are LF and a planted one. The lower diagonal pair (RF, LH) still gives
    the body's motion; the two lowest paws would not."""
    got = _odometry_of(motion, [0.0, 0.003, 0.003, 0.012], moving=(0, 3))
    np.testing.assert_allclose(got, motion, atol=2e-4)


def test_lagged_motion_is_a_first_order_lag_that_keeps_the_total():
    """A constant leg motion through ``lagged_motion``: after one time constant the lag
    reads 1 - 1/e of it (the closed form of a first-order lag), and once the legs stop
    the lagged increments have summed to the legs' whole motion; a NaN reading does
    not stay in the lag."""
    from aibojax.agent.sensors import lagged_motion

    dt, lag = 0.004, 0.08
    step = jnp.array([0.01, -0.002, 0.03])
    state, total = jnp.zeros(3), jnp.zeros(3)
    for k in range(400):
        state = lagged_motion(state, step if k < 100 else jnp.zeros(3), dt, lag)
        total = total + state
        if k == round(lag / dt) - 1:
            np.testing.assert_allclose(state, step * (1 - np.exp(-1)), rtol=1e-5)
    np.testing.assert_allclose(total, 100 * step, rtol=1e-4)
    # A NaN reading is NaN for its frame only; the lag then starts from rest.
    bad = lagged_motion(state, jnp.full(3, jnp.nan), dt, lag)
    assert bool(jnp.all(jnp.isnan(bad)))
    np.testing.assert_allclose(lagged_motion(bad, step, dt, lag),
                               step * (1 - np.exp(-dt / lag)), rtol=1e-5)
