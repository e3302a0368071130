"""Landmark observations, their measurement models, pose hypotheses and a percept simulator.

Observations are fixed-size masked arrays in the robot frame (x forward, y left, metres,
radians; bearings counter-clockwise from the robot's heading):

- landmarks (beacons and goal posts): kind, distance and bearing;
- field lines: distance to the (infinite) line and bearing of its nearest point;
- L corners and T junctions: kind, distance, bearing and orientation (the robot-frame
  direction of the L's bisector, or of the T's stem).

Symmetric features are handled honestly: a goal post says which goal but not which
post, a line or corner says nothing of which one it is, and the likelihood of such a
percept is its best match over every field feature of its kind, so it supports every
matching pose. Slot order carries no identity.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from aibojax.field import DEFAULT_FIELD, Field, beacon_positions, goal_posts, line_corners
from aibojax.field import line_segments as field_line_segments
from aibojax.localization.params import LocalizationParams
from aibojax.localization.pwl import wrap_angle
from aibojax.robot import constants as C
from aibojax.types import LandmarkObservations

# Landmark kinds: the four beacons (unique, order of field.BEACON_NAMES), then the
# yellow and the sky-blue goal posts (two candidates each).
NUM_LANDMARK_KINDS = 6
MAX_LANDMARKS = 4
MAX_LINES = 3
MAX_CORNERS = 2
L_CORNER, T_CORNER = 0, 1
MIN_RELATIVE_WEIGHT = 0.2  # hypotheses below this share of the best one are dropped


@struct.dataclass
class FieldFeatures:
    """The field's features as seen by the measurement models (metres, radians).

    landmark_xy: (6, 2, 2) candidate positions of each landmark kind.
    landmark_mask: (6, 2) bool, which candidates exist.
    line_a, line_b: (S, 2) end points of the straight line segments.
    corner_xy: (K, 2) corner positions; corner_kind: (K,) int32 0 = L, 1 = T.
    corner_dir: (K,) field-frame direction of the L's bisector or the T's stem.
    carpet: static (half length, half width) of the carpet, where a robot can be.
    """

    landmark_xy: jax.Array
    landmark_mask: jax.Array
    line_a: jax.Array
    line_b: jax.Array
    corner_xy: jax.Array
    corner_kind: jax.Array
    corner_dir: jax.Array
    carpet: tuple[float, float] = struct.field(pytree_node=False, default=(3.0, 2.0))


def _corner_directions(xy: np.ndarray, kind: np.ndarray, segs: np.ndarray) -> np.ndarray:
    """Bisector of each L and stem of each T, from the segments that end there.

    Two segments end at an L; at a T only the stem ends (the bar passes through).
    """
    dirs = []
    for p, k in zip(xy, kind, strict=True):
        arms = [(other - end) / np.linalg.norm(other - end)
                for a, b in segs for end, other in ((a, b), (b, a))
                if np.allclose(end, p, atol=1e-6)]
        if len(arms) != (1 if k == T_CORNER else 2):
            raise ValueError(f"corner at {p.tolist()}: expected {1 if k else 2} arms")
        v = np.sum(arms, axis=0)
        dirs.append(math.atan2(v[1], v[0]))
    return np.asarray(dirs, np.float32)


def field_features(field: Field = DEFAULT_FIELD) -> FieldFeatures:
    """Build ``FieldFeatures`` from a concrete ``Field`` (call outside jit)."""
    beacons = np.asarray(beacon_positions(field))
    posts = np.asarray(goal_posts(field))
    xy = np.zeros((NUM_LANDMARK_KINDS, 2, 2), np.float32)
    mask = np.zeros((NUM_LANDMARK_KINDS, 2), bool)
    xy[:4, 0], mask[:4, 0] = beacons, True
    xy[4:], mask[4:] = posts, True
    segs = np.asarray(field_line_segments(field))
    cxy, ckind = (np.asarray(a) for a in line_corners(field))
    carpet = (float(field.carpet_length) / 2, float(field.carpet_width) / 2)
    return FieldFeatures(
        landmark_xy=jnp.asarray(xy), landmark_mask=jnp.asarray(mask),
        line_a=jnp.asarray(segs[:, 0]), line_b=jnp.asarray(segs[:, 1]),
        corner_xy=jnp.asarray(cxy), corner_kind=jnp.asarray(ckind),
        corner_dir=jnp.asarray(_corner_directions(cxy, ckind, segs)),
        carpet=carpet,
    )




def empty_percepts() -> LandmarkObservations:
    """A frame with nothing seen."""
    def z(n):
        return jnp.zeros((n,), jnp.float32)

    def f(n):
        return jnp.zeros((n,), bool)

    return LandmarkObservations(
        lm_kind=jnp.zeros((MAX_LANDMARKS,), jnp.int32), lm_dist=z(MAX_LANDMARKS),
        lm_bearing=z(MAX_LANDMARKS), lm_valid=f(MAX_LANDMARKS),
        line_dist=z(MAX_LINES), line_bearing=z(MAX_LINES), line_valid=f(MAX_LINES),
        corner_kind=jnp.zeros((MAX_CORNERS,), jnp.int32), corner_dist=z(MAX_CORNERS),
        corner_bearing=z(MAX_CORNERS), corner_orient=z(MAX_CORNERS),
        corner_valid=f(MAX_CORNERS),
    )


def sanitize_percepts(p: LandmarkObservations) -> LandmarkObservations:
    """Mark slots with non-finite numbers or an unknown kind as not seen."""
    lm_ok = (jnp.isfinite(p.lm_dist) & jnp.isfinite(p.lm_bearing)
             & (p.lm_kind >= 0) & (p.lm_kind < NUM_LANDMARK_KINDS))
    line_ok = jnp.isfinite(p.line_dist) & jnp.isfinite(p.line_bearing)
    c_ok = (jnp.isfinite(p.corner_dist) & jnp.isfinite(p.corner_bearing)
            & jnp.isfinite(p.corner_orient) & (p.corner_kind >= 0) & (p.corner_kind <= 1))
    return p.replace(
        lm_valid=p.lm_valid & lm_ok, line_valid=p.line_valid & line_ok,
        corner_valid=p.corner_valid & c_ok,
        lm_kind=jnp.clip(p.lm_kind, 0, NUM_LANDMARK_KINDS - 1),
        lm_dist=jnp.where(lm_ok, p.lm_dist, 0.0), lm_bearing=jnp.where(lm_ok, p.lm_bearing, 0.0),
        line_dist=jnp.where(line_ok, p.line_dist, 0.0),
        line_bearing=jnp.where(line_ok, p.line_bearing, 0.0),
        corner_kind=jnp.clip(p.corner_kind, 0, 1),
        corner_dist=jnp.where(c_ok, p.corner_dist, 0.0),
        corner_bearing=jnp.where(c_ok, p.corner_bearing, 0.0),
        corner_orient=jnp.where(c_ok, p.corner_orient, 0.0),
    )


def num_seen(p: LandmarkObservations) -> jax.Array:
    """() int32 number of valid percepts in the frame."""
    return (jnp.sum(p.lm_valid) + jnp.sum(p.line_valid) + jnp.sum(p.corner_valid)).astype(
        jnp.int32)


def range_bearing(pose: jax.Array, xy: jax.Array):
    """Distance (m) and bearing (rad) of field points xy (..., 2) from pose (3,)."""
    v = xy - pose[:2]
    return jnp.hypot(v[..., 0], v[..., 1]), wrap_angle(jnp.arctan2(v[..., 1], v[..., 0]) - pose[2])


def line_range_bearing(pose: jax.Array, a: jax.Array, b: jax.Array):
    """Distance to the infinite lines through a, b (S, 2) and the bearing of their foot."""
    t = b - a
    n = jnp.stack([-t[:, 1], t[:, 0]], -1) / jnp.linalg.norm(t, axis=-1, keepdims=True)
    off = jnp.sum(n * (a - pose[:2]), -1)  # signed distance along n
    foot_dir = jnp.arctan2(n[:, 1] * jnp.sign(off + 1e-12), n[:, 0] * jnp.sign(off + 1e-12))
    return jnp.abs(off), wrap_angle(foot_dir - pose[2])


def _dist_sigma(d, params: LocalizationParams):
    return params.obs_sigma_dist_abs + params.obs_sigma_dist_rel * d


def _match(z2, cand_mask, params: LocalizationParams):
    """Per-slot likelihood from squared normalized residuals z2 (slots, candidates)."""
    fp = jnp.clip(params.false_positive, 0.0, 1.0)
    best = jnp.max(jnp.where(cand_mask, jnp.exp(-0.5 * z2), 0.0), axis=-1)
    return fp + (1 - fp) * best


def log_likelihood(pose: jax.Array, percepts: LandmarkObservations, features: FieldFeatures,
                   params: LocalizationParams) -> jax.Array:
    """log P(percepts | pose) up to a constant, () float32; pose (3,) (x, y, theta).

    Each valid percept contributes log(fp + (1 - fp) max_c exp(-z_c^2 / 2)), where z_c
    are its residuals (distance, bearing, orientation) against candidate feature c of
    its kind and fp is the false-positive rate. No percepts: 0.
    """
    return sum(log_likelihood_parts(pose, percepts, features, params))


def log_likelihood_parts(pose: jax.Array, percepts: LandmarkObservations,
                         features: FieldFeatures, params: LocalizationParams):
    """``log_likelihood``'s three terms, () float32 each: the landmarks' (beacons and
    goal posts, which say where on the field they are), the lines' and the corners'
    (which fit a pose and its mirror image alike)."""
    p = percepts
    sb, so = params.obs_sigma_bearing, params.obs_sigma_orient
    # landmarks: (slots, 2 candidates)
    d_hat, b_hat = range_bearing(pose, features.landmark_xy[p.lm_kind])
    z2 = ((p.lm_dist[:, None] - d_hat) / _dist_sigma(d_hat, params)) ** 2
    z2 = z2 + (wrap_angle(p.lm_bearing[:, None] - b_hat) / sb) ** 2
    lm = _match(z2, features.landmark_mask[p.lm_kind], params)
    # lines: (slots, segments)
    d_hat, b_hat = line_range_bearing(pose, features.line_a, features.line_b)
    z2 = ((p.line_dist[:, None] - d_hat) / _dist_sigma(d_hat, params)) ** 2
    z2 = z2 + (wrap_angle(p.line_bearing[:, None] - b_hat) / sb) ** 2
    ln = _match(z2, jnp.ones(z2.shape, bool), params)
    # corners: (slots, corners)
    d_hat, b_hat = range_bearing(pose, features.corner_xy)
    o_hat = wrap_angle(features.corner_dir - pose[2])
    z2 = ((p.corner_dist[:, None] - d_hat) / _dist_sigma(d_hat, params)) ** 2
    z2 = z2 + (wrap_angle(p.corner_bearing[:, None] - b_hat) / sb) ** 2
    z2 = z2 + (wrap_angle(p.corner_orient[:, None] - o_hat) / so) ** 2
    cn = _match(z2, p.corner_kind[:, None] == features.corner_kind[None], params)
    return (jnp.sum(jnp.where(p.lm_valid, jnp.log(lm), 0.0)),
            jnp.sum(jnp.where(p.line_valid, jnp.log(ln), 0.0)),
            jnp.sum(jnp.where(p.corner_valid, jnp.log(cn), 0.0)))


@struct.dataclass
class Hypotheses:
    """Full poses implied by percepts alone, with rough stds and weights.

    pose: (H, 3) (x, y, theta); sigma: (H, 3) std (m, m, rad); weight: (H,) >= 0,
    zero for slots that hold no hypothesis. landmark_log_lik: (H,) the log-likelihood of
    the frame's beacons and goal posts at each pose (``log_likelihood_parts``; -inf for
    empty slots).
    """

    pose: jax.Array
    sigma: jax.Array
    weight: jax.Array
    landmark_log_lik: jax.Array


def _rot(theta, v):
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], -1)


def _on_carpet(xy, features: FieldFeatures):
    return (jnp.abs(xy[..., 0]) <= features.carpet[0]) & (jnp.abs(xy[..., 1]) <= features.carpet[1])


def _polar(d, b):
    return jnp.stack([d * jnp.cos(b), d * jnp.sin(b)], -1)


def _inverse3(a: jax.Array) -> jax.Array:
    """Inverse of a 3 x 3 matrix by its adjugate: no LU factorization, whose pivoting
    is a loop (and a library call) per matrix."""
    b = jnp.roll(a, -1, axis=0)
    c = jnp.roll(a, -2, axis=0)
    cof = jnp.cross(b, c)  # row i: cofactors of a's row i
    det = jnp.dot(a[0], cof[0])
    return cof.T / det


def _refine_pair(pose0, lm_xy, obs, params: LocalizationParams, iterations: int = 3):
    """Gauss-Newton on the distance and bearing residuals of two landmarks.

    pose0 (3,) start; lm_xy (2, 2) landmark positions; obs (4,) (d1, b1, d2, b2).
    The rigid two-point match weighs the (poor) distances as much as the (good)
    bearings; this weighs each by its std. Returns (pose (3,), std (3,)), the std
    from the Gauss-Newton covariance (J^T J)^-1.
    """
    def residual(pose):
        d, b = range_bearing(pose, lm_xy)
        sd = _dist_sigma(d, params)
        sb = params.obs_sigma_bearing
        return jnp.stack([(obs[0] - d[0]) / sd[0], wrap_angle(obs[1] - b[0]) / sb,
                          (obs[2] - d[1]) / sd[1], wrap_angle(obs[3] - b[1]) / sb])

    pose = pose0
    for _ in range(iterations):  # unrolled: a loop costs a GPU more than three steps
        r = residual(pose)
        jac = jax.jacfwd(residual)(pose)
        delta = _inverse3(jac.T @ jac + 1e-6 * jnp.eye(3)) @ (-jac.T @ r)
        pose = pose + jnp.clip(delta, -0.5, 0.5)
        pose = pose.at[2].set(wrap_angle(pose[2]))
    jac = jax.jacfwd(residual)(pose)
    std = jnp.sqrt(jnp.abs(jnp.diag(_inverse3(jac.T @ jac + 1e-6 * jnp.eye(3)))))
    good = jnp.all(jnp.isfinite(pose)) & jnp.all(jnp.isfinite(std))
    return jnp.where(good, pose, pose0), jnp.where(good, jnp.minimum(std, 2.0), 2.0)


def pose_hypotheses(percepts: LandmarkObservations, features: FieldFeatures,
                    params: LocalizationParams) -> Hypotheses:
    """Poses fixed by percepts alone (no prior): pairs of landmarks and single corners.

    A pair of landmarks is a rigid two-point match of their robot-frame positions to
    every pair of candidate field positions, refined by Gauss-Newton; its weight is how
    well the landmarks' separation agrees with the observed one. A corner with its
    orientation gives one pose per field corner of its kind, each of weight 1 (all
    symmetric matches are kept). Poses off the carpet get 0.
    Each weight is then scaled by the likelihood of all the frame's percepts at that
    pose, relative to the best hypothesis.
    H = 6 pairs x 4 candidate pairs + 2 corners x 14 corners = 52.
    """
    p = percepts
    sb, so = params.obs_sigma_bearing, params.obs_sigma_orient
    ii, jj = np.triu_indices(MAX_LANDMARKS, 1)
    r = _polar(p.lm_dist, p.lm_bearing)  # (L, 2)
    cand = features.landmark_xy[p.lm_kind]  # (L, 2, 2)
    cmask = features.landmark_mask[p.lm_kind]  # (L, 2)
    f1 = cand[ii][:, :, None, :]  # (P, 2, 1, 2)
    f2 = cand[jj][:, None, :, :]  # (P, 1, 2, 2)
    r1, r2 = r[ii][:, None, None], r[jj][:, None, None]
    df, dr = f2 - f1, r2 - r1
    theta = wrap_angle(jnp.arctan2(df[..., 1], df[..., 0]) - jnp.arctan2(dr[..., 1], dr[..., 0]))
    xy = (f1 + f2) / 2 - _rot(theta, (r1 + r2) / 2)
    sd = jnp.hypot(_dist_sigma(p.lm_dist[ii], params), _dist_sigma(p.lm_dist[jj], params))
    sd = sd[:, None, None]
    baseline = jnp.linalg.norm(df, axis=-1)
    geo = jnp.exp(-0.5 * ((baseline - jnp.linalg.norm(dr, axis=-1)) / sd) ** 2)
    ok = (p.lm_valid[ii] & p.lm_valid[jj])[:, None, None]
    ok = ok & cmask[ii][:, :, None] & cmask[jj][:, None, :] & (baseline > 0.3)
    pair_pose = jnp.concatenate([xy, theta[..., None]], -1)
    f12 = jnp.stack(jnp.broadcast_arrays(f1, f2), -2)  # (P, 2, 2, 2 landmarks, 2)
    obs = jnp.stack([p.lm_dist[ii], p.lm_bearing[ii], p.lm_dist[jj], p.lm_bearing[jj]], -1)
    obs = jnp.broadcast_to(obs[:, None, None], ok.shape + (4,))
    pair_pose, pair_sigma = jax.vmap(jax.vmap(jax.vmap(
        lambda x0, f, o: _refine_pair(x0, f, o, params))))(pair_pose, f12, obs)
    ok = ok & _on_carpet(pair_pose[..., :2], features)
    pair_pose, pair_sigma = pair_pose.reshape(-1, 3), pair_sigma.reshape(-1, 3)
    pair_w = jnp.where(ok, geo, 0.0).reshape(-1)
    # corners: (C, K)
    theta = wrap_angle(features.corner_dir[None] - p.corner_orient[:, None])
    rc = _polar(p.corner_dist, p.corner_bearing)[:, None]
    xy = features.corner_xy[None] - _rot(theta, rc)
    ok = p.corner_valid[:, None] & (p.corner_kind[:, None] == features.corner_kind[None])
    ok = ok & _on_carpet(xy, features)
    s_xy = jnp.hypot(_dist_sigma(p.corner_dist, params), p.corner_dist * jnp.hypot(sb, so))
    s_xy = jnp.broadcast_to(s_xy[:, None], ok.shape)
    corner_pose = jnp.concatenate([xy, theta[..., None]], -1).reshape(-1, 3)
    corner_sigma = jnp.stack([s_xy, s_xy, jnp.full(ok.shape, so)], -1).reshape(-1, 3)
    corner_w = ok.astype(jnp.float32).reshape(-1)
    poses = jnp.concatenate([pair_pose, corner_pose])
    weight = jnp.concatenate([pair_w, corner_w])
    # every percept of the frame votes: a symmetric match that a unique landmark
    # contradicts loses its weight, one that nothing contradicts keeps it
    lm_ll, line_ll, corner_ll = jax.vmap(log_likelihood_parts, in_axes=(0, None, None, None))(
        poses, p, features, params)
    ll = jnp.where(weight > 0, lm_ll + line_ll + corner_ll, -jnp.inf)
    weight = weight * jnp.exp(ll - jnp.maximum(jnp.max(ll), -1e30))
    # A beacon or goal post that a pose contradicts costs it a factor false_positive
    # only: the floor keeps false percepts from vetoing. Keeping just the hypotheses
    # near the best turns that factor into a veto of poses (above all the mirror image
    # of the true one, which the symmetric lines and corners fit as well) that the
    # identified landmarks do not support, while a pose and its mirror that fit
    # everything seen equally both stay.
    weight = jnp.where(weight >= MIN_RELATIVE_WEIGHT * jnp.max(weight), weight, 0.0)
    weight = jnp.where(jnp.isfinite(weight), weight, 0.0)
    return Hypotheses(pose=poses, sigma=jnp.concatenate([pair_sigma, corner_sigma]),
                      weight=weight, landmark_log_lik=jnp.where(weight > 0, lm_ll, -jnp.inf))


@struct.dataclass
class SensorSim:
    """Percept simulator settings: camera, ranges, noise, misses and false positives."""

    fov: float = math.radians(C.CAMERA_FOVX_DEG)  # horizontal field of view, rad
    range_landmark: float = 4.5
    range_line: float = 2.0  # the report: lines detected well within about 2 m
    range_corner: float = 2.0
    sigma_dist_abs: float = 0.03
    sigma_dist_rel: float = 0.08
    sigma_bearing: float = math.radians(3.0)
    sigma_orient: float = math.radians(8.0)
    p_miss: float = 0.2
    p_false: float = 0.05  # per frame and per percept type


def _in_view(bearing, dist, pan, max_range, sim: SensorSim):
    return (jnp.abs(wrap_angle(bearing - pan)) < sim.fov / 2) & (dist < max_range) & (dist > 0.1)


def _compact(valid, n, *arrays):
    order = jnp.argsort(~valid, stable=True)[:n]
    return (valid[order],) + tuple(a[order] for a in arrays)


def simulate_percepts(key: jax.Array, pose: jax.Array, pan: jax.Array,
                      features: FieldFeatures, sim: SensorSim) -> LandmarkObservations:
    """Observations a camera at ``pose`` (3,) looking along bearing ``pan`` (rad) reports.

    Features inside the field of view and range are detected with probability
    1 - p_miss, with noisy distance (std abs + rel * d), bearing and orientation; each
    percept type may add one false positive (random kind, distance, in-view bearing).
    """
    ks = jax.random.split(key, 12)

    def noisy_dist(k, d):
        return d + (sim.sigma_dist_abs + sim.sigma_dist_rel * d) * jax.random.normal(k, d.shape)

    def noisy_angle(k, a, s):
        return wrap_angle(a + s * jax.random.normal(k, a.shape))

    def false_one(k, lo, hi):
        k1, k2, k3 = jax.random.split(k, 3)
        seen = jax.random.uniform(k1) < sim.p_false
        d = jax.random.uniform(k2, (), minval=lo, maxval=hi)
        b = pan + jax.random.uniform(k3, (), minval=-sim.fov / 2, maxval=sim.fov / 2)
        return seen, d, wrap_angle(b)

    # landmarks: the 4 beacons and the 4 posts
    lm_xy = jnp.concatenate([features.landmark_xy[:4, 0], features.landmark_xy[4:].reshape(4, 2)])
    lm_kind = jnp.array([0, 1, 2, 3, 4, 4, 5, 5], jnp.int32)
    d, b = range_bearing(pose, lm_xy)
    seen = _in_view(b, d, pan, sim.range_landmark, sim) & (
        jax.random.uniform(ks[0], d.shape) >= sim.p_miss)
    fs, fd, fb = false_one(ks[1], 0.3, sim.range_landmark)
    fk = jax.random.randint(ks[2], (), 0, NUM_LANDMARK_KINDS)
    lm = _compact(jnp.append(seen, fs), MAX_LANDMARKS, jnp.append(lm_kind, fk),
                  jnp.append(noisy_dist(ks[3], d), fd),
                  jnp.append(noisy_angle(ks[4], b, sim.sigma_bearing), fb))
    # lines: visible if a point of the segment is in view and in range
    s = jnp.linspace(0.0, 1.0, 17)[:, None, None]
    pts = features.line_a + s * (features.line_b - features.line_a)  # (17, S, 2)
    pd, pb = range_bearing(pose, pts)
    vis = jnp.any(_in_view(pb, pd, pan, sim.range_line, sim), axis=0)
    d, b = line_range_bearing(pose, features.line_a, features.line_b)
    seen = vis & (jax.random.uniform(ks[5], d.shape) >= sim.p_miss)
    fs, fd, fb = false_one(ks[6], 0.1, sim.range_line)
    ln = _compact(jnp.append(seen, fs), MAX_LINES, jnp.append(noisy_dist(ks[7], d), fd),
                  jnp.append(noisy_angle(ks[8], b, sim.sigma_bearing), fb))
    # corners
    d, b = range_bearing(pose, features.corner_xy)
    o = wrap_angle(features.corner_dir - pose[2])
    seen = _in_view(b, d, pan, sim.range_corner, sim) & (
        jax.random.uniform(ks[9], d.shape) >= sim.p_miss)
    fs, fd, fb = false_one(ks[10], 0.2, sim.range_corner)
    # One subkey per draw: the false corner's kind and orientation are independent of
    # the noise of the true corners.
    k_kind, k_orient, *kk = jax.random.split(ks[11], 5)
    fkind = jax.random.randint(k_kind, (), 0, 2)
    fo = jax.random.uniform(k_orient, (), minval=-math.pi, maxval=math.pi)
    cn = _compact(jnp.append(seen, fs), MAX_CORNERS,
                  jnp.append(features.corner_kind, fkind),
                  jnp.append(noisy_dist(kk[0], d), fd),
                  jnp.append(noisy_angle(kk[1], b, sim.sigma_bearing), fb),
                  jnp.append(noisy_angle(kk[2], o, sim.sigma_orient), fo))
    return LandmarkObservations(
        lm_kind=lm[1], lm_dist=lm[2], lm_bearing=lm[3], lm_valid=lm[0],
        line_dist=ln[1], line_bearing=ln[2], line_valid=ln[0],
        corner_kind=cn[1], corner_dist=cn[2], corner_bearing=cn[3], corner_orient=cn[4],
        corner_valid=cn[0],
    )
