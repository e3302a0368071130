"""What a real ERS-7 senses each camera frame, and the camera pose it implies.

The robot does not know its pose on the field. It knows its joint angles (servo
encoders), the direction of gravity in its body frame (the accelerometer), whether a
ball is held under its chin (chin sensor), the image, its odometry (from its joints,
``leg_odometry``, or from the walk it commanded), and what its teammates sent. From the joints and
gravity alone it can place its camera in the *robot frame*: the ground frame under the
torso origin, x forward along the torso's heading, y left, z up (Impossibles 2007
report, section 4.7, pixel to ground through the head's kinematic chain).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.comm.message import Inbox
from aibojax.robot import constants as C
from aibojax.robot.kinematics import camera_pose, leg_fk


@struct.dataclass
class Sensors:
    """One camera frame's sensing.

    image: (160, 208, 3) uint8 YCbCr camera frame.
    leg_joints: (12,) rad, legs LF, RF, LH, RH, each (J1, J2, J3).
    head_joints: (3,) rad (tilt, pan, nod).
    gravity: (3,) unit vector of gravity in the body frame (accelerometer; (0, 0, -1)
      when the torso is level).
    odometry: (3,) (dx m, dy m, dtheta rad) since the last frame, robot frame, from the
      legs' joint angles or the commanded walk (noisy; see ``closed_loop.LoopWorld``).
    inbox: what the teammates' messages brought this frame.
    chin: () bool, the chin sensor: a ball is held under the chin (the ERS-7's chin
      switch and head near distance sensor feel it where the camera cannot see it).
    oracle_pose: (3,) the true (x, y, theta): read only by the true-pose oracle baseline
      (``AgentConfig.localization = "oracle"``), which measures what localization costs;
      a robot's own tick never reads it.
    """

    image: jax.Array
    leg_joints: jax.Array
    head_joints: jax.Array
    gravity: jax.Array
    odometry: jax.Array
    inbox: Inbox
    chin: jax.Array
    oracle_pose: jax.Array


def level_from_body(gravity: jax.Array) -> jax.Array:
    """(3, 3) rotation taking body-frame vectors into a frame with the same heading and a
    vertical z, from the measured gravity (3,) in the body frame (roll and pitch only)."""
    g = gravity / jnp.maximum(jnp.linalg.norm(gravity), 1e-9)
    up = -g  # world z in body coordinates
    # The heading axis: body x with its vertical component removed.
    x = jnp.array([1.0, 0.0, 0.0], up.dtype)
    fwd = x - jnp.dot(x, up) * up
    fwd = fwd / jnp.maximum(jnp.linalg.norm(fwd), 1e-9)
    left = jnp.cross(up, fwd)
    return jnp.stack([fwd, left, up])


def levelled_paws(leg_joints: jax.Array, gravity: jax.Array) -> jax.Array:
    """(4, 3) the paw centres (LF, RF, LH, RH) in the levelled body frame, metres, from the
    measured leg joints (12,) rad and gravity (3,) in the body frame."""
    paws = jax.vmap(leg_fk)(jnp.arange(4), leg_joints.reshape(4, 3))
    return paws @ level_from_body(gravity).T


def leg_odometry(legs_before: jax.Array, gravity_before: jax.Array, legs_after: jax.Array,
                 gravity_after: jax.Array) -> jax.Array:
    """(3,) (dx, dy m, dtheta rad): the body's planar motion between two joint readings
    (12,) (one 8 ms motion frame apart), in the levelled body frame of the first.

    Odometry from the robot's own joint encoders: the two lowest paws of the first
    reading are taken to stand still on the carpet (a trot's stance pair), so the body
    moved by the opposite of their motion in the body frame. Paws that slip make it
    wrong, as on the real robot.
    """
    p0 = levelled_paws(legs_before, gravity_before)
    p1 = levelled_paws(legs_after, gravity_after)
    stance = jnp.argsort(p0[:, 2])[:2]
    a0, a1 = p0[stance, :2], p1[stance, :2]
    v0, v1 = a0[1] - a0[0], a1[1] - a1[0]
    # p1 = R(-dtheta) (p0 - d) for a paw fixed on the ground
    dtheta = -jnp.arctan2(v0[0] * v1[1] - v0[1] * v1[0], v0 @ v1)
    c, s = jnp.cos(dtheta), jnp.sin(dtheta)
    rotated = a1 @ jnp.array([[c, s], [-s, c]], a1.dtype)  # R(dtheta) applied to each row
    return jnp.concatenate([jnp.mean(a0 - rotated, 0), dtheta[None]])


def body_height(leg_joints: jax.Array, gravity: jax.Array) -> jax.Array:
    """() m, the torso origin's height above the carpet: that of the lowest paw below
    it, from the measured leg joints (12,) and gravity (3,) (paw centres by forward
    kinematics, levelled by gravity), plus the paw radius."""
    return -jnp.min(levelled_paws(leg_joints, gravity)[:, 2]) + C.PAW_RADIUS


def camera_in_robot_frame(leg_joints: jax.Array, head_joints: jax.Array,
                          gravity: jax.Array) -> jax.Array:
    """(4, 4) robot_from_camera (MuJoCo camera convention: x right, y up, looking along -z).

    The torso's height is ``body_height``. The torso origin is the robot frame's origin
    seen from above.
    """
    r = level_from_body(gravity)
    height = body_height(leg_joints, gravity)
    robot_from_body = jnp.eye(4, dtype=r.dtype).at[:3, :3].set(r).at[2, 3].set(height)
    return robot_from_body @ camera_pose(head_joints)
