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
import numpy as np
from flax import struct

from aibojax.comm.message import Inbox
from aibojax.robot import constants as C
from aibojax.robot.kinematics import camera_pose, leg_fk

# The leg odometry's calibration (``calibrated_leg_odometry``): fit by least squares to
# C MuJoCo's true torso motion over the localize scenario's five-point path (8 worlds x
# 20 s, seed 1, the learned walk): ``python eval/calibrate_leg_odometry.py``.
# The fit (error summed over 1 s windows, rms, against the truth): gains alone 0.051 m
# ahead, 0.024 m sideways, 0.31 rad of heading; lagged and scaled 0.037 m, 0.021 m,
# 0.19 rad (lags of 64-96 ms do about as well).
LEG_ODOMETRY_LAG = 0.096  # s
LEG_ODOMETRY_GAIN = np.array([1.26, 0.96, 1.26], np.float32)  # dx, dy, dtheta
# What is left of its error, per camera frame (32 ms), from the same fit's 1 s window rms
# over sqrt(31 frames) (the errors of neighbouring frames are correlated, so a frame's
# own error is smaller): 6.6 mm ahead, 3.8 mm sideways, 0.034 rad of heading; the
# re-recorded five-point trace (seed 0) gives 7.6 mm, 3.9 mm, 0.033 rad.
LEG_ODOMETRY_SIGMA_XY = 0.006  # m per frame, besides 10% of the motion
LEG_ODOMETRY_SIGMA_THETA = 0.03  # rad per frame, besides 10% of the turn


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

    Odometry from the robot's own joint encoders: the walk is a trot, diagonal paws in
    phase (LF with RH, RF with LH; Impossibles 2007 report, section 6.1.1), so the
    diagonal pair that is lower in the first reading is taken to stand still on the
    carpet, and the body moved by the opposite of its paws' motion in the body frame.
    (The two lowest paws of a frame are a front or a side pair in 30% of the frames of
    the learned walk; the body does not stand on those.) Paws that slip make it wrong,
    as on the real robot: ``calibrated_leg_odometry`` corrects what slips on average.
    """
    p0 = levelled_paws(legs_before, gravity_before)
    p1 = levelled_paws(legs_after, gravity_after)
    first = p0[0, 2] + p0[3, 2] <= p0[1, 2] + p0[2, 2]
    stance = jnp.where(first, jnp.array([0, 3]), jnp.array([1, 2]))
    a0, a1 = p0[stance, :2], p1[stance, :2]
    v0, v1 = a0[1] - a0[0], a1[1] - a1[0]
    # p1 = R(-dtheta) (p0 - d) for a paw fixed on the ground
    dtheta = -jnp.arctan2(v0[0] * v1[1] - v0[1] * v1[0], v0 @ v1)
    c, s = jnp.cos(dtheta), jnp.sin(dtheta)
    rotated = a1 @ jnp.array([[c, s], [-s, c]], a1.dtype)  # R(dtheta) applied to each row
    return jnp.concatenate([jnp.mean(a0 - rotated, 0), dtheta[None]])


def lagged_motion(lagged: jax.Array, moved: jax.Array, dt: float,
                  lag: float = LEG_ODOMETRY_LAG) -> jax.Array:
    """(..., 3) the legs' motion through a first-order lag of time constant ``lag`` s: the
    last ``lagged`` (..., 3) moved on by the raw leg odometry ``moved`` (..., 3) (dx, dy m,
    dtheta rad; ``leg_odometry`` composed over ``dt`` s). The lag keeps the total: the
    lagged increments sum to the same motion.

    In physics the body does not follow its paws at once: when the legs change their
    sweep (the learned walk at 0.4 m/s turns as it goes), the planted paws slip and the
    body keeps moving the old way for a while; against C MuJoCo's true body motion the
    lagged leg odometry is closer than the raw one (``LEG_ODOMETRY_LAG``).

    A non-finite reading passes through for its frame (localization then takes the
    motion as unknown) and the lag starts over from rest after it."""
    keep = float(np.exp(-dt / lag)) if lag > 0 else 0.0
    lagged = jnp.where(jnp.isfinite(lagged), lagged, 0.0)
    return keep * lagged + (1.0 - keep) * moved


def calibrated_leg_odometry(lagged: jax.Array,
                            gain: jax.Array | np.ndarray = LEG_ODOMETRY_GAIN) -> jax.Array:
    """(..., 3) odometry (dx, dy m, dtheta rad) of one camera frame from the lagged leg
    motion (``lagged_motion``) scaled per component by ``gain`` (3,): the paws slip, so
    the legs read less than the body moves (``LEG_ODOMETRY_GAIN``)."""
    return lagged * gain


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
