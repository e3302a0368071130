"""Parameters shared by every localizer: odometry noise, observation noise, beliefs.

``LocalizationParams`` is a pytree of floats, so it may be vmapped or randomized like
any other input; ``check_params`` validates concrete values with errors naming the
field. Inside jitted code, values out of range are clipped (see each method).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class LocalizationParams:
    """Noise models and method knobs. SI units: metres, radians, per update."""

    # odometry noise: std = abs + rel * |motion| per update
    odo_sigma_xy_abs: float = 0.005
    odo_sigma_xy_rel: float = 0.1
    odo_sigma_theta_abs: float = 0.01
    odo_sigma_theta_rel: float = 0.1
    # motion used in place of a non-finite odometry reading: none, with this std
    odo_nan_sigma_xy: float = 0.05
    odo_nan_sigma_theta: float = 0.2
    # observations: distance std = abs + rel * distance; bearing/orientation std
    obs_sigma_dist_abs: float = 0.05
    obs_sigma_dist_rel: float = 0.1
    obs_sigma_bearing: float = math.radians(4.0)
    obs_sigma_orient: float = math.radians(10.0)
    # probability that a percept is a false positive (the likelihood's floor)
    false_positive: float = 0.05
    # PLPDL: belief p of a sensor density (seed 5-6), and the spread that triggers
    # a request for more sensing and a sensor reset
    belief: float = 0.3
    reset_spread_xy: float = 0.5
    reset_spread_theta: float = 0.5
    # PLPDL and MCL-SRL: consecutive frames of observations far from the estimate
    # that count as a kidnap and reseed from observations
    kidnap_frames: float = 5.0
    # Markov: share of uniform belief mixed in after each sensor update
    uniform_mix: float = 1e-3
    # MCL: share of particles drawn uniformly after each sensor update
    injection: float = 0.01
    # MCL-SRL (Lenser & Veloso): mean likelihood below which particles are replaced
    srl_threshold: float = 0.3


_RANGES = {
    "false_positive": (0.0, 1.0),
    "belief": (0.0, 1.0),
    "uniform_mix": (0.0, 1.0),
    "injection": (0.0, 1.0),
    "srl_threshold": (0.0, 1.0),
}


def check_params(params: LocalizationParams) -> LocalizationParams:
    """Raise ``ValueError`` naming the field if a concrete value is out of range."""
    for name in params.__dataclass_fields__:
        value = float(getattr(params, name))
        lo, hi = _RANGES.get(name, (0.0, math.inf))
        if not math.isfinite(value) or not lo <= value <= hi:
            raise ValueError(f"LocalizationParams.{name} = {value!r}: must be in [{lo}, {hi}]")
    return params


def odometry_noise(odometry: jax.Array, params: LocalizationParams):
    """Clean odometry and its noise std.

    odometry: (3,) float32 (dx, dy, dtheta) in the robot frame at the start of the
    update, metres and radians. A reading with any non-finite entry is replaced by
    no motion with the larger ``odo_nan_*`` noise (defined behaviour, not NaN).
    Returns (odometry (3,), sigma (3,)).
    """
    odometry = jnp.asarray(odometry, jnp.float32)
    finite = jnp.all(jnp.isfinite(odometry))
    odo = jnp.where(finite, odometry, 0.0)
    step = jnp.hypot(odo[0], odo[1])
    s_xy = params.odo_sigma_xy_abs + params.odo_sigma_xy_rel * step
    s_th = params.odo_sigma_theta_abs + params.odo_sigma_theta_rel * jnp.abs(odo[2])
    sigma = jnp.stack([s_xy, s_xy, s_th])
    nan_sigma = jnp.stack([params.odo_nan_sigma_xy, params.odo_nan_sigma_xy,
                           params.odo_nan_sigma_theta]).astype(jnp.float32)
    return odo, jnp.where(finite, sigma, nan_sigma)
