"""Kinematics against MuJoCo's own forward kinematics of the MJCF."""

import chex
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from aibojax.robot import constants as C
from aibojax.robot.head import look_at
from aibojax.robot.kinematics import camera_pose, leg_fk, leg_ik, leg_points
from aibojax.sim import physics


@pytest.fixture(scope="module")
def model():
    return physics.load_model("accurate")


def _kinematics(model, legs=None, head=None):
    data = mujoco.MjData(model)
    data.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]  # body frame = world frame
    if legs is not None:
        data.qpos[7:19] = legs.ravel()
    if head is not None:
        data.qpos[19:22] = head
    mujoco.mj_kinematics(model, data)
    mujoco.mj_camlight(model, data)
    return data


def test_fk_matches_mujoco(model):
    rng = np.random.default_rng(0)
    lo, hi = C.LEG_JOINT_RANGE[..., 0], C.LEG_JOINT_RANGE[..., 1]
    fk = jax.jit(jax.vmap(leg_points))
    for _ in range(20):
        joints = rng.uniform(lo, hi)
        data = _kinematics(model, legs=joints)
        points = np.asarray(fk(jnp.arange(4), jnp.asarray(joints, jnp.float32)))
        for i, leg in enumerate(C.LEGS):
            np.testing.assert_allclose(points[i, 1], data.body(f"{leg}_shank").xpos, atol=1e-5)
            np.testing.assert_allclose(points[i, 2], data.site(f"{leg}_paw").xpos, atol=1e-5)


def test_ik_round_trips_fk():
    rng = np.random.default_rng(1)
    with jax.enable_x64(True):
        ik = jax.jit(jax.vmap(leg_ik))
        fk = jax.jit(jax.vmap(leg_fk))
        legs = jnp.asarray(np.repeat(np.arange(4), 250))
        # Reachable targets: FK of joints inside the limits, away from the knee's lower stop.
        lo = C.LEG_JOINT_RANGE[..., 0] + np.deg2rad([5, 2, 30])
        hi = C.LEG_JOINT_RANGE[..., 1] - np.deg2rad(5)
        joints = rng.uniform(lo[legs], hi[legs])
        targets = fk(legs, jnp.asarray(joints))
        solved, ok = ik(legs, targets)
        assert bool(jnp.all(ok))
        err = np.linalg.norm(np.asarray(fk(legs, solved) - targets), axis=-1)
        assert err.max() <= 1e-6, err.max()
        lo_all, hi_all = C.LEG_JOINT_RANGE[legs, :, 0], C.LEG_JOINT_RANGE[legs, :, 1]
        assert np.all(np.asarray(solved) >= lo_all - 1e-12)
        assert np.all(np.asarray(solved) <= hi_all + 1e-12)


def test_ik_unreachable_is_flagged_and_finite():
    # Too close to the shoulder, too far away, and straight above it (J1 out of range).
    offsets = jnp.array([[0.0, 0.0, 0.0], [0.3, 0.0, -0.3], [0.0, 0.0, 0.12]])
    for leg in range(4):
        for offset in offsets:
            joints, ok = leg_ik(leg, jnp.asarray(C.shoulder_positions()[leg]) + offset)
            assert not bool(ok)
            assert bool(jnp.all(jnp.isfinite(joints)))
            assert np.all(np.asarray(joints) >= C.LEG_JOINT_RANGE[leg, :, 0] - 1e-6)
            assert np.all(np.asarray(joints) <= C.LEG_JOINT_RANGE[leg, :, 1] + 1e-6)


def test_ik_traced_once():
    @jax.jit
    @chex.assert_max_traces(n=1)
    def solve(leg, p):
        return leg_ik(leg, p)

    chex.clear_trace_counter()
    for leg in range(4):
        solve(jnp.int32(leg), jnp.asarray(C.shoulder_positions()[leg] + [0, 0, -0.11]))


def test_camera_pose_matches_mujoco(model):
    rng = np.random.default_rng(2)
    pose = jax.jit(camera_pose)
    for _ in range(20):
        head = rng.uniform(C.HEAD_JOINT_RANGE[:, 0], C.HEAD_JOINT_RANGE[:, 1])
        data = _kinematics(model, head=head)
        cam = data.camera("camera")
        t = np.asarray(pose(jnp.asarray(head, jnp.float32)))
        np.testing.assert_allclose(t[:3, 3], cam.xpos, atol=1e-5)
        np.testing.assert_allclose(t[:3, :3], cam.xmat.reshape(3, 3), atol=1e-5)


def test_look_at_points_the_optical_axis_at_the_target():
    body = jnp.eye(4).at[:3, 3].set(jnp.array([0.3, -0.2, 0.125]))
    yaw = 0.4
    body = body.at[:2, :2].set(jnp.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]))
    rng = np.random.default_rng(3)
    look = jax.jit(look_at)
    for _ in range(20):
        rel = rng.uniform(0.2, 1.5) * np.array([np.cos(a := rng.uniform(-1.2, 1.2)), np.sin(a)])
        target = np.asarray(body[:2, :2]) @ rel + np.asarray(body[:2, 3])
        joints, ok = look(jnp.asarray(target, jnp.float32), body)
        assert bool(ok)
        t = np.asarray(camera_pose(joints, body))
        origin, forward = t[:3, 3], -t[:3, 2]
        hit = origin + forward * (-origin[2] / forward[2])
        np.testing.assert_allclose(hit[:2], target, atol=1e-4)
        assert np.all(np.asarray(joints) >= C.HEAD_JOINT_RANGE[:, 0] - 1e-6)
        assert np.all(np.asarray(joints) <= C.HEAD_JOINT_RANGE[:, 1] + 1e-6)


def test_look_at_behind_is_unreachable_and_clamped():
    joints, ok = look_at(jnp.array([-1.0, 0.05]), jnp.eye(4).at[2, 3].set(0.125))
    assert not bool(ok)
    assert np.all(np.asarray(joints) >= C.HEAD_JOINT_RANGE[:, 0] - 1e-6)
    assert np.all(np.asarray(joints) <= C.HEAD_JOINT_RANGE[:, 1] + 1e-6)
