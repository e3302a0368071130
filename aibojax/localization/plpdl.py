"""Piecewise Linear Probability Distribution Localization (PLPDL, report section 5.2-5.4).

The belief is three independent piecewise-linear densities, over x, y (metres) and
the heading theta (radians, circular), each with ``capacity`` break points.

Movement update: x' = x + dX, y' = y + dY, theta' = theta + dTheta, each a
convolution with a triangular density of the odometry increment. The increment is
measured in the robot frame and must be carried into the field frame, which needs the
heading; independence forbids carrying the heading's density into x and y, so the
rotation uses the heading of the main cluster, and the heading's spread enters
first-order as extra translation noise (step length times heading std, on both axes).
A belief that holds two headings (a symmetric mistake) moves both x, y hypotheses with
the main heading: this is the price of the independent-density model.

Sensor update (report's equation 5-6): per-variable sensor densities, mixtures of triangles at the
coordinates that the percepts imply, are mixed in with belief p:
- full poses from landmark pairs and from corners (``observation.pose_hypotheses``);
- x, y from one landmark given the heading estimate, and the heading from one
  landmark given the position estimate;
- x (or y) from one line given the heading, and the heading up to a quarter turn from
  the line's direction (every field line is axis-aligned).
Each implied value is weighted by how well it agrees with the current densities plus
a floor, so ambiguous percepts keep every match alive. A belief that is kept (no reset)
takes each value as a measurement of its main cluster, their Gaussian product
(``_fused``): mixed in as it is, a value wider than the belief could only widen it.

Sensor resetting (Lenser & Veloso): when a main cluster's spread passes its threshold
the state raises ``request_sensing`` (the report's 5.4 flowchart asks vision for more)
and, as soon as the percepts fix a full pose, the densities are reseeded from the
percepts alone. The same happens after ``kidnap_frames`` consecutive frames whose
percepts are unlikely at the estimate (mean likelihood per percept below
``srl_threshold``).

Symmetry: the field's lines and corners look the same from a pose and from its mirror
image (half a turn about the centre); its goals (yellow, sky-blue) and beacons (each
unique) do not. So full poses that an identified landmark contradicts are dropped
(``observation.pose_hypotheses``), resets and kidnap reseeds happen only in frames with
a beacon or goal post, and in a frame of lines and corners alone the previous belief is
the prior that picks the side: a hypothesis whose mirror image agrees better with it
is dropped. A frame whose beacons and goals fit the estimate's mirror image far better
than the estimate (``MIRROR_MARGIN``) reseeds at once, without waiting
``kidnap_frames``.

Misreads (an L reported where a T is, lines off) make the percepts unlikely at a right
estimate too, so a reseed (reset or kidnap) takes only full poses that the frame's
beacons and goal posts support (``SUPPORT_MARGIN``), and a kidnap one that they fit
better than the estimate. Implied values are also gated about the main cluster
(``GATE``): values from lines and corners must lie near it (a corner matches a dozen
field corners), values from beacons and goals may lie just outside the belief's support,
so a seen goal corrects a heading that the leg odometry let drift.

Cost: every step has fixed trip counts and no data-dependent loop (see ``pwl``), so a
vmapped batch runs in lockstep on a GPU.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.localization import pwl
from aibojax.localization.observation import (
    FieldFeatures,
    LandmarkObservations,
    log_likelihood,
    log_likelihood_parts,
    num_seen,
    pose_hypotheses,
    range_bearing,
    sanitize_percepts,
)
from aibojax.localization.params import LocalizationParams, odometry_noise
from aibojax.localization.pwl import PWL, wrap_angle

SQRT6 = math.sqrt(6.0)
FLOOR = 0.05  # weight kept by implied values that disagree with a lost belief
TOP_K = 12  # implied values kept per variable and frame
MIN_CLUSTER_MASS = 0.6  # a main cluster with less is ambiguous (e.g. symmetric modes)
# log-likelihood by which the estimate's mirror image must explain a frame better to be
# taken as the truth: one landmark's worth (a landmark that does not fit at a pose is
# still worth the false-positive rate, 0.05 = e^-3)
MIRROR_MARGIN = 3.0
# A frame's beacons and goal posts support a full pose when they fit it better than as
# false positives all, by this much log-likelihood (one landmark within about 2.2 std);
# a reseed needs a pose they fit better than the estimate by as much
SUPPORT_MARGIN = 1.0
# Gate of implied values around the main cluster: values farther than GATE x (cluster
# std (+) the value's std) count little. Unlike the belief's own density, whose
# triangles have compact support, the gate reaches past the cluster's edge.
GATE = 2.0
# rad: the widest heading one landmark's bearing may imply (its std, from the bearing's
# and the position's uncertainty) to be mixed in at all
HEAD_SIGMA_MAX = 1.0
# Gate of the Gaussian product (``_fused``): a value farther from the main cluster than
# FUSE_GATE x hypot(cluster std, the value's std) contradicts it; its product with the
# cluster would narrow the belief about the wrong place, so it is mixed in as it is
FUSE_GATE = 3.0
# Heading from one field line: every field line is axis-aligned, so the field direction
# of a seen line's foot is one of the four axis directions, and the one nearest the
# estimate's gives the heading. Without it the heading between landmark sightings rests
# on leg odometry alone: a striker with its head on the ball sees lines but few
# landmarks, and its heading drifted 10-30 degrees while it walked round the ball (the
# lines halve its heading error, replayed). Its std (rad) is about the line bearing's
# error in the image; it enters with full weight.
LINE_HEADING_SIGMA = 0.07


@dataclasses.dataclass(frozen=True)
class PLPDLConfig:
    """Static sizes: break points per density and the pruning area."""

    capacity: int = 32
    prune_area: float = 1e-4


@struct.dataclass
class PLPDLState:
    """x, y: linear PWL (capacity,) metres; theta: circular PWL (capacity,) radians.

    request_sensing: () bool, the report's "more sensor data" flag.
    mismatch: () float32, consecutive frames whose percepts are unlikely at the estimate.
    """

    x: PWL
    y: PWL
    theta: PWL
    params: LocalizationParams
    request_sensing: jax.Array
    mismatch: jax.Array


def init(key: jax.Array, params: LocalizationParams, pose: jax.Array | None = None,
         sigma: float = 0.1, *, cfg: PLPDLConfig, features: FieldFeatures) -> PLPDLState:
    """Uniform over the carpet and all headings, or triangles at ``pose`` (3,)."""
    del key
    n = cfg.capacity
    if pose is None:
        x = pwl.uniform(-features.carpet[0], features.carpet[0], n)
        y = pwl.uniform(-features.carpet[1], features.carpet[1], n)
        th = pwl.uniform_circular(n)
    else:
        pose = jnp.asarray(pose, jnp.float32)
        h = jnp.float32(SQRT6 * sigma)
        x, y = pwl.triangle(pose[0], h, n), pwl.triangle(pose[1], h, n)
        th = pwl.sum_of_triangles(pose[2:3], h[None], jnp.ones(1), n, circular=True)
    return PLPDLState(x, y, th, params, jnp.bool_(pose is None), jnp.float32(0.0))


def _pair(a, b):
    """Two pytrees of equal structure and shapes stacked on a new leading axis.

    The x and y densities go through the same operations; vmapping over the pair puts
    one copy of each operation in the program instead of two, which roughly halves
    what XLA must compile for them (the step's compile time is mostly these ops).
    """
    return jax.tree.map(lambda u, v: jnp.stack([u, v]), a, b)


def _unpair(t):
    return jax.tree.map(lambda a: a[0], t), jax.tree.map(lambda a: a[1], t)


def _clusters(state: PLPDLState):
    """Main-cluster (mass (3,), mean (3,), std (3,)) of the x, y and theta densities."""
    xy = jax.vmap(pwl.main_cluster)(_pair(state.x, state.y))
    th = pwl.main_cluster(state.theta)
    return tuple(jnp.append(a, b) for a, b in zip(xy, th, strict=True))


def estimate(state: PLPDLState):
    """(pose (3,), uncertainty (3,)): main-cluster means and stds of x, y, theta."""
    _, mean, std = _clusters(state)
    return mean, std


def _too_spread(state: PLPDLState) -> jax.Array:
    """The report's threshold test: a main cluster too wide, or holding too little mass."""
    mass, _, std = _clusters(state)
    prm = state.params
    return ((jnp.maximum(std[0], std[1]) > prm.reset_spread_xy)
            | (std[2] > prm.reset_spread_theta) | (jnp.min(mass) < MIN_CLUSTER_MASS))


def motion_update(state: PLPDLState, odometry: jax.Array, key: jax.Array,
                  cfg: PLPDLConfig) -> PLPDLState:
    """Convolve each density with its odometry increment (see the module docstring).

    odometry: (3,) (dx, dy, dtheta) in the robot frame, metres and radians.
    """
    del key
    odo, sig = odometry_noise(odometry, state.params)
    pose, spread = estimate(state)
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    dx = c * odo[0] - s * odo[1]
    dy = s * odo[0] + c * odo[1]
    s_xy = jnp.hypot(sig[0], jnp.hypot(odo[0], odo[1]) * jnp.minimum(spread[2], 1.0))

    def moved(d, delta, sd):
        return pwl.convolution_candidates(d, delta, SQRT6 * sd)

    xy = jax.vmap(moved, in_axes=(0, 0, None))(_pair(state.x, state.y), jnp.stack([dx, dy]), s_xy)
    return _simplified(state, xy, moved(state.theta, odo[2], sig[2]), cfg)


def _simplified(state: PLPDLState, xy: pwl.Candidates, theta: pwl.Candidates,
                cfg: PLPDLConfig) -> PLPDLState:
    """The state with the densities from candidates of x and y (stacked, (2, K)) and of
    theta: pruned as one batch, so the chain of pruning steps runs once per update."""
    xy, theta = pwl.simplify([xy, theta], cfg.capacity, cfg.prune_area)
    x, y = _unpair(xy)
    return state.replace(x=x, y=y, theta=theta)


def _agreement(d: PWL, v: jax.Array, floor: jax.Array) -> jax.Array:
    """Density of d at values v, scaled so the largest is 1; ``floor`` added."""
    q = pwl.evaluate(d, v)
    return floor + q / jnp.maximum(jnp.max(d.ys), 1e-30)


def _gate(v: jax.Array, mean: jax.Array, spread: jax.Array, sigma: jax.Array,
          circular: bool = False) -> jax.Array:
    """exp(-z^2 / 2) of values v (...) about the main cluster's mean, z in units of
    ``GATE`` x hypot(cluster std, the values' own std ``sigma``)."""
    d = wrap_angle(v - mean) if circular else v - mean
    return jnp.exp(-0.5 * (d / (GATE * jnp.hypot(spread, sigma))) ** 2)


def _pose_gate(poses: jax.Array, sigmas: jax.Array, mean: jax.Array,
               spread: jax.Array) -> jax.Array:
    """``_gate`` (H,) of full poses (H, 3) with stds (H, 3): the product over x, y, theta."""
    return (_gate(poses[:, 0], mean[0], spread[0], sigmas[:, 0])
            * _gate(poses[:, 1], mean[1], spread[1], sigmas[:, 1])
            * _gate(poses[:, 2], mean[2], spread[2], sigmas[:, 2], circular=True))


def _supported(hyp, p: LandmarkObservations, prm: LocalizationParams) -> jax.Array:
    """(H,) bool: the frame's beacons and goal posts fit each full pose better than as
    false positives all (by ``SUPPORT_MARGIN``); every pose, in a frame without them.

    A corner matches every field corner of its kind; where the landmarks seen fit none
    of those poses (a junction misread as an L, say), the corner fixes nothing.
    """
    n = jnp.sum(p.lm_valid)
    floor = n * jnp.log(jnp.clip(prm.false_positive, 1e-6, 1.0))
    return (n == 0) | (hyp.landmark_log_lik > floor + SUPPORT_MARGIN)


def _joint_agreement(state: PLPDLState, poses: jax.Array, floor: jax.Array) -> jax.Array:
    """Agreement (H,) of full poses (H, 3) with the belief: the product over x, y, theta."""
    return (_agreement(state.x, poses[:, 0], floor) * _agreement(state.y, poses[:, 1], floor)
            * _agreement(state.theta, poses[:, 2], floor))


def mirror_pose(pose: jax.Array) -> jax.Array:
    """The pose (..., 3) turned half a turn about the field's centre, where the field's
    lines and corners look exactly the same (its goals and beacons do not)."""
    return jnp.stack([-pose[..., 0], -pose[..., 1], wrap_angle(pose[..., 2] + jnp.pi)], -1)


def _mix_in(d: PWL, centers, sigmas, weights, belief, replace) -> pwl.Candidates:
    """Candidates of d mixed with the density of the top-K weighted triangles: with
    share 1 where ``replace``, else belief p times the largest weight (at most 1). The
    sensor density is normalized, so without that factor values that all disagree with
    the belief (weights near FLOOR**3, e.g. a false corner) would move it as much as
    good ones."""
    w, i = jax.lax.top_k(weights, TOP_K)
    share = jnp.where(replace, 1.0, belief * jnp.minimum(w[0], 1.0))
    return pwl.triangle_mixture_candidates(d, centers[i], SQRT6 * sigmas[i], w, share)


def _implied_values(state: PLPDLState, p: LandmarkObservations, features: FieldFeatures,
                    identified: jax.Array):
    """Per-variable implied values: (x, y, theta) each as (centers, sigmas, weights).

    identified: () bool, the frame holds a beacon or a goal post (colour and kind say
    which), so its full-pose hypotheses are not symmetric.
    """
    prm = state.params
    pose, spread = estimate(state)
    sb = prm.obs_sigma_bearing
    # values conditioned on the estimate are only as good as it is: use them when the
    # conditioning variables are well known (half the reset thresholds)
    # A belief that tracks weights values by their agreement alone; the floor that
    # keeps every match alive is for a lost one. With the floor, a symmetric wrong match
    # (a line on the other side) feeds on its own agreement up to about a fifth of the
    # mass, and noise then swaps the modes.
    floor = jnp.where(state.request_sensing, FLOOR, 0.0)
    heading_known = spread[2] < 0.5 * prm.reset_spread_theta

    # full poses, weighted by geometry and by agreement with the belief. Lines and
    # corners alone fit a pose and its mirror image equally: there the previous belief
    # picks the side, and a hypothesis whose mirror image it prefers is dropped.
    # Poses that the beacons and goals seen do not support are dropped; the landmarks'
    # poses may lie just outside the belief's support (the gate lets them in), the
    # symmetric ones must lie near the belief as well (a corner matches a dozen).
    hyp = pose_hypotheses(p, features, prm)
    agree = _joint_agreement(state, hyp.pose, floor)
    side = identified | (agree >= _joint_agreement(state, mirror_pose(hyp.pose), floor))
    near = _pose_gate(hyp.pose, hyp.sigma, pose, spread)
    agree = jnp.where(identified, jnp.maximum(agree, near), agree * near)
    supported = _supported(hyp, p, prm)
    w_full = hyp.weight * supported * agree * side

    # one landmark: position given the heading, heading given the position
    cand = features.landmark_xy[p.lm_kind]  # (L, 2, 2)
    ok = p.lm_valid[:, None] & features.landmark_mask[p.lm_kind]
    ang = pose[2] + p.lm_bearing[:, None]
    pos = cand - p.lm_dist[:, None, None] * jnp.stack([jnp.cos(ang), jnp.sin(ang)], -1)
    s_pos = (prm.obs_sigma_dist_abs + prm.obs_sigma_dist_rel * p.lm_dist
             + p.lm_dist * (sb + spread[2]))[:, None] * jnp.ones(ok.shape)
    w_pos = ok * heading_known * jnp.maximum(
        _agreement(state.x, pos[..., 0], floor) * _agreement(state.y, pos[..., 1], floor),
        _gate(pos[..., 0], pose[0], spread[0], s_pos) * _gate(pos[..., 1], pose[1], spread[1],
                                                              s_pos))
    d_lm, b_lm = range_bearing(pose, cand)
    head = wrap_angle(b_lm + pose[2] - p.lm_bearing[:, None])
    s_head = sb + jnp.hypot(spread[0], spread[1]) / jnp.maximum(d_lm, 0.3)
    # A landmark's bearing pins the heading whenever the position is known well enough
    # for its range (s_head under HEAD_SIGMA_MAX), so a spread belief still learns its
    # heading and then, from the same landmarks, its position: with the heading unknown
    # no landmark gives the position, and a belief 0.6 m and 0.6 rad wide that saw one
    # beacon a frame for 3 s stayed that wide while this asked for a position spread
    # under 0.5 m. The gate lets a heading off by more than the belief's width (turns
    # the leg odometry missed) be corrected.
    w_head = ok * (s_head < HEAD_SIGMA_MAX) * jnp.maximum(
        _agreement(state.theta, head, floor), _gate(head, pose[2], spread[2], s_head, True))

    # one line: the coordinate across it, given the heading
    t = features.line_b - features.line_a
    vertical = jnp.abs(t[:, 0]) < jnp.abs(t[:, 1])  # normal along x
    phi = pose[2] + p.line_bearing[:, None]  # field direction of the line's foot
    foot = p.line_dist[:, None] * jnp.where(vertical, jnp.cos(phi), jnp.sin(phi))
    coord = jnp.where(vertical, features.line_a[:, 0], features.line_a[:, 1]) - foot
    across = jnp.where(vertical, jnp.abs(jnp.cos(phi)), jnp.abs(jnp.sin(phi)))
    mis = jnp.arccos(jnp.clip(across, 0.0, 1.0))
    s_line = jnp.broadcast_to(
        (prm.obs_sigma_dist_abs + prm.obs_sigma_dist_rel * p.line_dist)[:, None], coord.shape)
    w_line = p.line_valid[:, None] * heading_known * jnp.exp(
        -0.5 * (mis / (sb + spread[2])) ** 2)
    w_line_x = (w_line * vertical * _agreement(state.x, coord, floor)
                * _gate(coord, pose[0], spread[0], s_line))
    w_line_y = (w_line * ~vertical * _agreement(state.y, coord, floor)
                * _gate(coord, pose[1], spread[1], s_line))
    # one line: the heading, the axis direction nearest the estimate's foot direction
    quarter = 0.5 * jnp.pi
    foot_dir = pose[2] + p.line_bearing
    head_line = wrap_angle(jnp.round(foot_dir / quarter) * quarter - p.line_bearing)
    s_line_head = jnp.full(head_line.shape, LINE_HEADING_SIGMA)
    w_line_head = p.line_valid * jnp.maximum(
        _agreement(state.theta, head_line, floor),
        _gate(head_line, pose[2], spread[2], s_line_head, True))

    def cat(*a):
        return jnp.concatenate([jnp.reshape(v, -1) for v in a])

    xs = (cat(hyp.pose[:, 0], pos[..., 0], coord), cat(hyp.sigma[:, 0], s_pos, s_line),
          cat(w_full, w_pos, w_line_x))
    ys = (cat(hyp.pose[:, 1], pos[..., 1], coord), cat(hyp.sigma[:, 1], s_pos, s_line),
          cat(w_full, w_pos, w_line_y))
    ts = (cat(hyp.pose[:, 2], head, head_line), cat(hyp.sigma[:, 2], s_head, s_line_head),
          cat(w_full, w_head, w_line_head))
    return xs, ys, ts, hyp, supported, pose, spread


def sensor_update(state: PLPDLState, percepts: LandmarkObservations, key: jax.Array,
                  cfg: PLPDLConfig, features: FieldFeatures) -> PLPDLState:
    """Mix the percepts' per-variable densities in with belief p (report's equation 5-6), or reset.

    Resets (a belief too spread, or a kidnap) reseed from what the percepts imply, and
    only in frames with a beacon or a goal post: a frame of lines and corners fits a pose
    and its mirror image alike, so there the previous belief stays the prior. An empty
    (or all-invalid) percept set leaves the state unchanged.
    """
    del key
    prm = state.params
    p = sanitize_percepts(percepts)
    identified = jnp.any(p.lm_valid)
    xs, ys, ts, hyp, supported, pose, spread = _implied_values(state, p, features, identified)
    # a fix: a full pose that the beacons and goals seen support
    fix = (hyp.weight > 0.5) & supported
    fixes_pose = identified & jnp.any(fix)
    # kidnap evidence (Lenser & Veloso): the percepts are unlikely at the estimate
    seen = num_seen(p)
    lm_ll, line_ll, corner_ll = log_likelihood_parts(pose, p, features, prm)
    ll = lm_ll + line_ll + corner_ll
    per_percept = jnp.exp(ll / jnp.maximum(seen, 1))
    bad = (seen > 0) & (per_percept < prm.srl_threshold)
    mismatch = jnp.where(bad, state.mismatch + 1, jnp.where(seen > 0, 0.0, state.mismatch))
    # a belief on the wrong side of the field: the beacons and goals seen fit the
    # estimate's mirror image far better than the estimate, so one frame reseeds it
    mirrored = identified & (log_likelihood(mirror_pose(pose), p, features, prm)
                             > ll + MIRROR_MARGIN)
    # Misread corners and lines make the percepts unlikely at a right estimate too:
    # only a pose that the beacons and goals fit better than the estimate reseeds.
    better = (jnp.max(jnp.where(fix, hyp.landmark_log_lik, -jnp.inf))
              > lm_ll + SUPPORT_MARGIN)
    kidnapped = fixes_pose & better & ((mismatch >= prm.kidnap_frames) | mirrored)

    # A belief too spread to trust is replaced (p = 1) by what the percepts imply,
    # still weighted by agreement with it; after a kidnap, by the percepts alone.
    reset = fixes_pose & _too_spread(state)
    belief = jnp.clip(prm.belief, 0.0, 1.0)
    n = hyp.weight.shape[0]
    keep = ~kidnapped  # a kidnap drops the partial (belief-conditioned) values too

    def weights(w):
        return jnp.concatenate([jnp.where(kidnapped, hyp.weight * supported, w[:n]),
                                w[n:] * keep])

    def mix(d, c, sg, w, mean, spread, circular=False):
        # A belief that is kept takes each value as a measurement of its main cluster
        # (``_fused``); a replaced one takes the values as they are.
        replace = reset | kidnapped
        fc, fs = _fused(c, sg, mean, spread, circular)
        return _mix_in(d, jnp.where(replace, c, fc), jnp.where(replace, sg, fs), w, belief,
                       replace)

    xy = jax.vmap(mix)(
        _pair(state.x, state.y), jnp.stack([xs[0], ys[0]]), jnp.stack([xs[1], ys[1]]),
        jnp.stack([weights(xs[2]), weights(ys[2])]), pose[:2], spread[:2])
    new = _simplified(state, xy, mix(state.theta, ts[0], ts[1], weights(ts[2]), pose[2],
                                     spread[2], circular=True), cfg)
    new = new.replace(mismatch=jnp.where(kidnapped, 0.0, mismatch))
    new = new.replace(request_sensing=_too_spread(new))
    # nothing seen: the state stays exactly as it was (not merely the same functions)
    return jax.tree.map(lambda a, b: jnp.where(seen > 0, a, b), new, state)


def _fused(centers: jax.Array, sigmas: jax.Array, mean: jax.Array, spread: jax.Array,
           circular: bool = False) -> tuple[jax.Array, jax.Array]:
    """Implied values (centers, sigmas (V,)) of one variable as measurements of a main
    cluster (mean, std ``spread`` ()): the product of two Gaussians, each value moved
    toward the mean and narrowed, by the gain k = spread^2 / (spread^2 + sigma^2).

    The report's update mixes the sensor density in (equation 5-6). Mixed in as it is,
    a value wider than the cluster can only widen the belief, however well it agrees:
    two goal posts seen from a kick-off place 3 m away imply the heading and the
    position across to 0.6 rad and 1.9 m (std; which post is which the colour does not
    say), and mixing them in took a robot standing at its known place from a spread of
    0.1 m to 1.9 m within four frames. Their product with the cluster is never wider
    than it; a precise value (a lost belief) is left almost as it is. A value beyond
    ``FUSE_GATE`` is no measurement of the cluster (a kidnap, a wrong match) and is
    returned as it is."""
    var = jnp.maximum(spread ** 2 + sigmas ** 2, 1e-12)
    k = spread ** 2 / var
    off = wrap_angle(centers - mean) if circular else centers - mean
    moved = mean + k * off
    moved = wrap_angle(moved) if circular else moved
    inside = off ** 2 < FUSE_GATE ** 2 * var
    return jnp.where(inside, moved, centers), jnp.where(inside, jnp.sqrt(k) * sigmas, sigmas)


def memory_bytes(cfg: PLPDLConfig) -> int:
    """Bytes of belief per robot: three densities of capacity points (x, y float32)
    and a count, plus the three flags/counters."""
    return 3 * (2 * 4 * cfg.capacity + 4) + 3 * 4
