"""ERS-7 pinhole camera: pixels to rays, rays to the ground, points to pixels (report section 4.3).

Conventions:

- A camera pose is a (4, 4) float32 homogeneous transform ``frame_from_camera`` in
  MuJoCo's camera convention: camera x to the right of the image, y up, looking along
  -z. ``frame`` is any frame whose z = 0 plane is the floor (the world frame, or the
  robot frame on the floor under the body, which gives robot-relative positions).
- Image coordinates are continuous (x, y) in pixels with the origin at the top-left
  corner of the image, x to the right and y down; the centre of pixel (row v, column u)
  is (u + 0.5, v + 0.5). Images are (160, 208) rows by columns.

The report's equations 4-3 to 4-7 intersect the two planes of a pixel's column and row with
the floor for a camera with tilt and roll and then rotate by the pan. Here the same ray
is written once with a full rotation matrix, so any pan, tilt and roll (and any camera
position) are handled by the same code.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.robot import constants as C

WIDTH = C.CAMERA_WIDTH
HEIGHT = C.CAMERA_HEIGHT
HFOV_DEG = C.CAMERA_FOVX_DEG
VFOV_DEG = C.CAMERA_FOVY_DEG


@struct.dataclass
class Intrinsics:
    """Pinhole intrinsics: image size in pixels and the full fields of view in radians."""

    width: int = struct.field(pytree_node=False, default=WIDTH)
    height: int = struct.field(pytree_node=False, default=HEIGHT)
    hfov: float = math.radians(HFOV_DEG)
    vfov: float = math.radians(VFOV_DEG)

    @property
    def fx(self):
        """Horizontal focal length in pixels."""
        return (self.width / 2) / jnp.tan(self.hfov / 2)

    @property
    def fy(self):
        """Vertical focal length in pixels."""
        return (self.height / 2) / jnp.tan(self.vfov / 2)


ERS7 = Intrinsics()


def camera_pose(position, pan: float, tilt: float, roll: float = 0.0) -> jax.Array:
    """A stand-in ``frame_from_camera`` pose from a position and pan, tilt, roll.

    Args:
      position: (3,) camera centre in the frame, metres.
      pan: rotation about the frame's z axis, radians; 0 looks along +x, positive left.
      tilt: elevation of the optical axis, radians; negative looks down.
      roll: rotation about the optical axis, radians; positive turns the camera's x
        axis toward its y axis (the scene then appears turned clockwise).
    Returns:
      (4, 4) float32 pose.
    """
    position = jnp.asarray(position, jnp.float32)
    cp, sp = jnp.cos(pan), jnp.sin(pan)
    ct, st = jnp.cos(tilt), jnp.sin(tilt)
    forward = jnp.stack([cp * ct, sp * ct, st])
    left = jnp.stack([-sp, cp, jnp.zeros_like(cp)])
    up = jnp.cross(forward, left)
    cr, sr = jnp.cos(roll), jnp.sin(roll)
    right0 = -left
    right = cr * right0 + sr * up
    up_r = -sr * right0 + cr * up
    rot = jnp.stack([right, up_r, -forward], axis=1)
    pose = jnp.eye(4, dtype=jnp.float32)
    return pose.at[:3, :3].set(rot.astype(jnp.float32)).at[:3, 3].set(position)


def pixel_rays(pose: jax.Array, xy: jax.Array, intr: Intrinsics = ERS7) -> jax.Array:
    """Ray directions in the pose's frame through image points.

    Args:
      pose: (4, 4) frame_from_camera.
      xy: (..., 2) continuous image coordinates in pixels (see module docstring).
    Returns:
      (..., 3) float32 directions (not normalized: camera-frame z component is -1).
    """
    m = xy[..., 0] - intr.width / 2
    n = intr.height / 2 - xy[..., 1]
    d_cam = jnp.stack([m / intr.fx, n / intr.fy, -jnp.ones_like(m)], axis=-1)
    return d_cam @ pose[:3, :3].T


def pixel_to_plane(
    pose: jax.Array, xy: jax.Array, height=0.0, intr: Intrinsics = ERS7
) -> tuple[jax.Array, jax.Array]:
    """Intersect the rays through image points with the horizontal plane z = height.

    Args:
      pose: (4, 4) frame_from_camera.
      xy: (..., 2) image coordinates in pixels.
      height: plane height in metres (scalar or broadcastable to xy[..., 0]).
    Returns:
      points (..., 3) float32 in the pose's frame, metres, and valid (...,) bool: the
      ray meets the plane in front of the camera. Invalid points are zero.
    """
    return ray_to_plane(pose, pixel_rays(pose, xy, intr), height)


def ray_to_plane(pose: jax.Array, d: jax.Array, height=0.0) -> tuple[jax.Array, jax.Array]:
    """Intersect rays from the camera along directions d (..., 3) (the pose's frame, any
    length) with the plane z = height: points (..., 3) and valid (...,) as
    ``pixel_to_plane``."""
    origin = pose[:3, 3]
    dz = d[..., 2]
    t = (height - origin[2]) / jnp.where(jnp.abs(dz) > 1e-9, dz, 1e-9)
    valid = (t > 0) & (jnp.abs(dz) > 1e-9)
    p = origin + t[..., None] * d
    return jnp.where(valid[..., None], p, 0.0), valid


def pixel_to_ground(
    pose: jax.Array, xy: jax.Array, intr: Intrinsics = ERS7
) -> tuple[jax.Array, jax.Array]:
    """Floor point (x, y) seen at image points (report's equations 4-3 to 4-7).

    Returns (..., 2) float32 metres in the pose's frame and (...,) bool valid (the ray
    points below the horizon).
    """
    p, valid = pixel_to_plane(pose, xy, 0.0, intr)
    return p[..., :2], valid


def ground_to_pixel(
    pose: jax.Array, points: jax.Array, intr: Intrinsics = ERS7
) -> tuple[jax.Array, jax.Array]:
    """Project points of the pose's frame into the image.

    Args:
      pose: (4, 4) frame_from_camera.
      points: (..., 3) metres, or (..., 2) floor points (z = 0).
    Returns:
      xy (..., 2) float32 image coordinates in pixels and (...,) bool in_front (the point
      is in front of the camera; it may still lie outside the image).
    """
    if points.shape[-1] == 2:
        points = jnp.concatenate([points, jnp.zeros_like(points[..., :1])], axis=-1)
    p_cam = (points - pose[:3, 3]) @ pose[:3, :3]
    depth = -p_cam[..., 2]
    in_front = depth > 1e-6
    safe = jnp.where(in_front, depth, 1.0)
    x = intr.width / 2 + intr.fx * p_cam[..., 0] / safe
    y = intr.height / 2 - intr.fy * p_cam[..., 1] / safe
    return jnp.stack([x, y], axis=-1), in_front


def pixel_centres(intr: Intrinsics = ERS7) -> jax.Array:
    """(H, W, 2) float32 image coordinates of every pixel centre."""
    u = jnp.arange(intr.width, dtype=jnp.float32) + 0.5
    v = jnp.arange(intr.height, dtype=jnp.float32) + 0.5
    uu, vv = jnp.meshgrid(u, v)
    return jnp.stack([uu, vv], axis=-1)


def check_pose(pose) -> None:
    """Raise ValueError naming the problem if ``pose`` is not a finite rigid (4, 4) pose.

    Host-side check for concrete inputs at API boundaries.
    """
    import numpy as np

    p = np.asarray(pose)
    if p.shape[-2:] != (4, 4):
        raise ValueError(f"camera pose: expected shape (..., 4, 4), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("camera pose: contains NaN or infinite values")
    rot = p[..., :3, :3]
    err = np.abs(np.einsum("...ji,...jk->...ik", rot, rot) - np.eye(3)).max()
    if err > 1e-3:
        raise ValueError(f"camera pose: rotation part is not orthonormal (error {err:.3g})")
