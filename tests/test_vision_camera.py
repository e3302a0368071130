"""Camera model against MuJoCo: its fixed camera (mjv_select) and mj_ray on the same pose."""

import math

import chex
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from aibojax.vision import camera

# MuJoCo derives the horizontal field of view from fovy and the aspect ratio, so the
# reference test uses the matching hfov (56.87 deg, within 0.05 deg of the ERS-7 figure).
MJ_INTR = camera.Intrinsics(
    hfov=2 * math.atan(math.tan(math.radians(camera.VFOV_DEG) / 2) * 208 / 160)
)

POSES = [  # position, pan, tilt, roll
    ((0.0, 0.0, 0.15), 0.0, -0.4, 0.0),
    ((0.3, -0.2, 0.25), 0.7, -0.6, 0.2),
    ((-1.0, 0.5, 0.1), -2.0, -0.25, -0.3),
]


def _mjcf(pose: np.ndarray) -> str:
    x_axis, y_axis = pose[:3, 0], pose[:3, 1]
    pos = " ".join(f"{v:.9f}" for v in pose[:3, 3])
    xy = " ".join(f"{v:.9f}" for v in np.concatenate([x_axis, y_axis]))
    return f"""<mujoco><worldbody>
      <geom name="floor" type="plane" size="20 20 0.1"/>
      <camera name="cam" pos="{pos}" xyaxes="{xy}" fovy="{camera.VFOV_DEG}"/>
    </worldbody></mujoco>"""


def _mujoco_ground_points(pose: np.ndarray, xy: np.ndarray):
    m = mujoco.MjModel.from_xml_string(_mjcf(pose))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    opt, cam = mujoco.MjvOption(), mujoco.MjvCamera()
    cam.type, cam.fixedcamid = mujoco.mjtCamera.mjCAMERA_FIXED, 0
    scn = mujoco.MjvScene(m, maxgeom=10)
    mujoco.mjv_updateScene(m, d, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
    out, hit = np.zeros((len(xy), 3)), np.zeros(len(xy), bool)
    for i, (x, y) in enumerate(xy):
        sel = np.zeros(3)
        ids = [np.zeros(1, np.int32) for _ in range(3)]
        g = mujoco.mjv_select(m, d, opt, 208 / 160, x / 208, 1 - y / 160, scn, sel, *ids)
        out[i], hit[i] = sel, g == 0
    return out, hit, (m, d)


@pytest.mark.parametrize("pos,pan,tilt,roll", POSES)
def test_pixel_to_ground_matches_mujoco_camera(pos, pan, tilt, roll):
    pose = np.asarray(camera.camera_pose(pos, pan, tilt, roll))
    rng = np.random.default_rng(0)
    xy = rng.uniform([0, 0], [208, 160], size=(40, 2))
    ref, hit, (m, d) = _mujoco_ground_points(pose, xy)
    # MuJoCo's compiled camera frame equals the pose we gave it.
    np.testing.assert_allclose(d.cam_xmat.reshape(3, 3), pose[:3, :3], atol=1e-6)
    ours, valid = camera.pixel_to_ground(jnp.asarray(pose), jnp.asarray(xy, jnp.float32), MJ_INTR)
    ours = np.asarray(ours)
    assert hit.sum() >= 10
    np.testing.assert_array_equal(np.asarray(valid)[hit], True)
    dist = np.linalg.norm(ref[hit, :2] - pose[:2, 3], axis=1)
    err = np.linalg.norm(ours[hit] - ref[hit, :2], axis=1)
    assert np.all(err <= 1e-4 * np.maximum(dist, 1.0) ** 2 + 1e-4), err.max()

    # mj_ray from the camera centre along our ray reaches the same floor point.
    dirs = np.asarray(camera.pixel_rays(jnp.asarray(pose), jnp.asarray(xy, jnp.float32)))
    for i in np.flatnonzero(hit)[:10]:
        gid = np.zeros(1, np.int32)
        unit = dirs[i] / np.linalg.norm(dirs[i])
        t = mujoco.mj_ray(m, d, pose[:3, 3], unit, None, 1, -1, gid)
        hit_pt = pose[:3, 3] + t * unit
        ours_i, _ = camera.pixel_to_ground(jnp.asarray(pose), jnp.asarray(xy[i], jnp.float32))
        np.testing.assert_allclose(np.asarray(ours_i), hit_pt[:2], atol=1e-4 * max(t, 1) ** 2)


def test_ground_to_pixel_inverts_pixel_to_ground():
    pose = camera.camera_pose((0.2, 0.1, 0.2), 0.3, -0.5, 0.15)
    xy = jnp.asarray(np.random.default_rng(1).uniform([0, 80], [208, 160], (200, 2)), jnp.float32)
    g, valid = camera.pixel_to_ground(pose, xy)
    assert bool(valid.all())
    back, in_front = camera.ground_to_pixel(pose, g)
    assert bool(in_front.all())
    np.testing.assert_allclose(np.asarray(back), np.asarray(xy), atol=2e-3)


def test_projection_jits_once_and_vmaps():
    @jax.jit
    @chex.assert_max_traces(n=1)
    def ground(poses, xy):
        return jax.vmap(camera.pixel_to_ground, in_axes=(0, None))(poses, xy)

    poses = jnp.stack([camera.camera_pose((0, 0, h), 0.0, -0.5) for h in (0.1, 0.2, 0.3)])
    xy = jnp.asarray([[104.0, 159.0]])
    g, v = ground(poses, xy)
    ground(poses * 1.0, xy + 0.0)
    assert g.shape == (3, 1, 2) and bool(v.all())
    # Straight down the optical axis below the centre: distance grows with height.
    assert np.all(np.diff(np.asarray(g[:, 0, 0])) > 0)


def test_points_above_horizon_are_invalid():
    pose = camera.camera_pose((0, 0, 0.2), 0.0, 0.0)
    _, valid = camera.pixel_to_ground(pose, jnp.asarray([[104.0, 10.0], [104.0, 150.0]]))
    assert np.asarray(valid).tolist() == [False, True]


def test_check_pose_rejects_nan_and_bad_shape():
    pose = np.asarray(camera.camera_pose((0, 0, 0.2), 0.0, -0.3))
    camera.check_pose(pose)
    with pytest.raises(ValueError, match="NaN"):
        camera.check_pose(np.where(np.eye(4) > 0, np.nan, pose))
    with pytest.raises(ValueError, match="shape"):
        camera.check_pose(pose[:3])
