"""Piecewise-linear probability densities of fixed capacity (seed 5.3).

A ``PWL`` stores ``capacity`` break points: sorted ``xs`` (metres or radians), density
values ``ys`` (per unit of x) and the number ``count`` of valid points. Entries past
``count`` repeat the last valid point, so every segment sum (integral, moments) is
right without a mask: the padded segments have zero width. The density is continuous,
linear between break points and zero outside ``[xs[0], xs[count - 1]]``; densities
built here start and end at zero, which makes mixtures on the union of break points
exact.

The circular variant (``circular=True``, for headings) lives on ``[-pi, pi]``: its first
point is at ``-pi``, its last at ``pi``, and both carry the same value, so the density
wraps. Every function here is pure and jittable, and works unbatched (vmap batches it).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

PI = float(jnp.pi)
TWO_PI = 2 * PI


@struct.dataclass
class PWL:
    """A piecewise-linear density.

    xs: (N,) float32 sorted break points; entries >= count repeat xs[count - 1].
    ys: (N,) float32 density values >= 0 at the break points.
    count: () int32 number of valid break points, 2 <= count <= N.
    circular: static; True for a density on [-pi, pi] that wraps.
    """

    xs: jax.Array
    ys: jax.Array
    count: jax.Array
    circular: bool = struct.field(pytree_node=False, default=False)

    @property
    def capacity(self) -> int:
        return self.xs.shape[-1]


def wrap_angle(a: jax.Array) -> jax.Array:
    """Angles wrapped to [-pi, pi), radians."""
    return (a + PI) % TWO_PI - PI


def _segments(d: PWL):
    return d.xs[:-1], d.xs[1:], d.ys[:-1], d.ys[1:]


def _pad_from_mask(xs: jax.Array, ys: jax.Array, keep: jax.Array, capacity: int):
    """Compact the kept points (sorted by x) to the front of ``capacity`` slots and pad
    with the last kept one. Returns (xs, ys, count); at most ``capacity`` are kept."""
    slot = jnp.where(keep, jnp.cumsum(keep) - 1, capacity)
    count = jnp.minimum(jnp.sum(keep), capacity).astype(jnp.int32)
    out_x = jnp.zeros(capacity, xs.dtype).at[slot].set(xs, mode="drop")
    out_y = jnp.zeros(capacity, ys.dtype).at[slot].set(ys, mode="drop")
    fill = jnp.arange(capacity) >= count
    return (jnp.where(fill, out_x[count - 1], out_x), jnp.where(fill, out_y[count - 1], out_y),
            count)


def from_points(xs, ys, capacity: int, circular: bool = False) -> PWL:
    """A density from sorted points (K,), K <= capacity, padded; not normalized."""
    xs = jnp.asarray(xs, jnp.float32)
    ys = jnp.asarray(ys, jnp.float32)
    k = xs.shape[0]
    if k > capacity or k < 2:
        raise ValueError(f"from_points: need 2 <= len(xs) <= capacity={capacity}, got {k}")
    idx = jnp.minimum(jnp.arange(capacity), k - 1)
    return PWL(xs[idx], ys[idx], jnp.int32(k), circular)


def evaluate(d: PWL, x: jax.Array) -> jax.Array:
    """Density values at ``x`` (any shape); zero outside the support (linear case)."""
    if d.circular:
        x = wrap_angle(x)
    return jnp.interp(x, d.xs, d.ys, left=0.0, right=0.0)


def integrate(d: PWL) -> jax.Array:
    """Total mass, the integral of the density (trapezoids are exact here)."""
    x0, x1, y0, y1 = _segments(d)
    return jnp.sum((x1 - x0) * (y0 + y1) / 2)


def normalize(d: PWL) -> PWL:
    """Scale to unit mass. A density of zero (or non-finite) mass becomes flat on its
    support, so no NaN leaves this function."""
    mass = integrate(d)
    ok = jnp.isfinite(mass) & (mass > 1e-30)
    width = jnp.maximum(d.xs[-1] - d.xs[0], 1e-6)
    flat = jnp.full_like(d.ys, 1.0 / width)
    return d.replace(ys=jnp.where(ok, d.ys / jnp.where(ok, mass, 1.0), flat))


def _circular_moment(x0, x1, y0, y1):
    """Per-segment integral of f(x) exp(i x) for f linear between (x0, y0), (x1, y1).

    Antiderivative of (a + b x) e^{ix} is (b - i (a + b x)) e^{ix}.
    """
    w = x1 - x0
    b = jnp.where(w > 0, (y1 - y0) / jnp.where(w > 0, w, 1.0), 0.0)
    a = y0 - b * x0

    def anti(x):
        return (b - 1j * (a + b * x)) * jnp.exp(1j * x)

    return jnp.where(w > 0, anti(x1) - anti(x0), 0.0)


def _linear_moments(x0, x1, y0, y1, weight):
    """(mass, mean, variance) of the segments, each scaled by ``weight`` (0/1 mask)."""
    w = (x1 - x0) * weight
    mass = jnp.sum(w * (y0 + y1) / 2)
    safe = jnp.maximum(mass, 1e-30)
    mean = jnp.sum(w / 6 * ((2 * x0 + x1) * y0 + (x0 + 2 * x1) * y1)) / safe
    u0, u1 = x0 - mean, x1 - mean  # about the mean, so narrow peaks keep their precision
    m2 = jnp.sum(w / 12 * (y0 * (3 * u0**2 + 2 * u0 * u1 + u1**2)
                           + y1 * (u0**2 + 2 * u0 * u1 + 3 * u1**2))) / safe
    return mass, mean, jnp.maximum(m2, 0.0)


def _circular_moments(x0, x1, y0, y1, weight):
    """(mass, circular mean, circular standard deviation sqrt(-2 ln R)), radians."""
    w = (x1 - x0) * weight
    mass = jnp.sum(w * (y0 + y1) / 2)
    z = jnp.sum(_circular_moment(x0, x1, y0, y1) * weight)
    r = jnp.clip(jnp.abs(z) / jnp.maximum(mass, 1e-30), 1e-12, 1.0)
    return mass, jnp.angle(z), jnp.sqrt(-2 * jnp.log(r))


def mean(d: PWL) -> jax.Array:
    """Mean (circular mean for a circular density), in the units of x."""
    return moments(d)[1]


def variance(d: PWL) -> jax.Array:
    """Variance; for a circular density the square of the circular standard deviation."""
    spread = moments(d)[2]
    return spread**2 if d.circular else spread


def moments(d: PWL, weight: jax.Array | None = None):
    """(mass, mean, spread) over the segments selected by ``weight`` ((N-1,) 0/1).

    Spread is the variance for a linear density and the circular standard deviation
    (radians) for a circular one. ``weight=None`` takes every segment.
    """
    x0, x1, y0, y1 = _segments(d)
    if weight is None:
        weight = jnp.ones_like(x0)
    if d.circular:
        return _circular_moments(x0, x1, y0, y1, weight)
    return _linear_moments(x0, x1, y0, y1, weight)


def mode(d: PWL) -> jax.Array:
    """The break point of highest density (a PWL density peaks at a break point)."""
    return d.xs[jnp.argmax(d.ys)]


def main_cluster(d: PWL, frac: float = 0.1):
    """(mass, mean, std) of the peak around the mode, down to ``frac`` of its height.

    The cluster runs from the mode to the nearest break point on each side whose value
    is below ``frac * max``; for a circular density the run may wrap through +-pi.
    Returns the cluster's mass (its share of the density), mean and standard deviation.
    """
    n = d.capacity
    idx = jnp.arange(n)
    valid = idx < d.count
    top = jnp.argmax(d.ys)
    below = (d.ys < frac * d.ys[top]) & valid
    last = d.count - 1
    left = jnp.max(jnp.where(below & (idx < top), idx, -1))
    right = jnp.min(jnp.where(below & (idx > top), idx, n))
    seg = jnp.arange(n - 1)
    if d.circular:
        # Without a low point on one side, the run goes on from the other end of the
        # array: point count-1 and point 0 are the same angle.
        left_wrap = jnp.max(jnp.where(below & (idx > top), idx, -1))
        right_wrap = jnp.min(jnp.where(below & (idx < top), idx, n))
        inside = (seg >= jnp.maximum(left, 0)) & (seg < jnp.minimum(right, last))
        inside = inside | ((left < 0) & (left_wrap >= 0) & (seg >= left_wrap) & (seg < last))
        inside = inside | ((right >= n) & (right_wrap < n) & (seg < right_wrap))
        no_low = (left < 0) & (right >= n)
        inside = jnp.where(no_low, seg < last, inside)
        mass, mu, std = moments(d, inside.astype(d.ys.dtype))
        return mass, mu, std
    lo = jnp.maximum(left, 0)
    hi = jnp.minimum(right, last)
    inside = ((seg >= lo) & (seg < hi)).astype(d.ys.dtype)
    mass, mu, var = moments(d, inside)
    return mass, mu, jnp.sqrt(var)


PRUNE_ROUNDS = 4  # rounds of removal below the area threshold
CAP_ROUNDS = 3  # rounds of removal of the smallest areas while over capacity


def prune(xs: jax.Array, ys: jax.Array, keep: jax.Array, capacity: int,
          threshold: float, circular: bool = False) -> PWL:
    """Drop middle points of small triangles and cap the count (seed 5.3).

    xs, ys, keep: (K,) candidate points sorted by x and a mask of the usable ones.
    The area of the triangle a point makes with its two neighbours is exactly the L1
    change its removal makes. A round removes, at once, the interior points that are
    local minima of (area, index) (never neighbours, so their areas add up) and are
    small enough: below ``threshold`` in the first ``PRUNE_ROUNDS`` rounds, then also
    among the smallest that must go to reach ``capacity`` in ``CAP_ROUNDS`` more.
    Points still over capacity after that go by smallest area in one last round. End
    points are never removed; the count never grows. Fixed trip counts keep this cheap
    under vmap, and every round is one loop body, so XLA compiles it once.
    Returns a normalized PWL of the given capacity.
    """
    k = xs.shape[0]
    idx = jnp.arange(k)
    first = jnp.min(jnp.where(keep, idx, k))
    final = jnp.max(jnp.where(keep, idx, -1))
    last_round = PRUNE_ROUNDS + CAP_ROUNDS

    def areas(mask):
        """Log triangle area of each kept interior point (inf elsewhere), neighbours."""
        prev = jax.lax.cummax(jnp.where(mask, idx, -1))
        prev = jnp.concatenate([jnp.array([-1]), prev[:-1]])
        nxt = jax.lax.cummin(jnp.where(mask, idx, k), reverse=True)
        nxt = jnp.concatenate([nxt[1:], jnp.array([k])])
        pi, ni = jnp.clip(prev, 0, k - 1), jnp.clip(nxt, 0, k - 1)
        a = 0.5 * jnp.abs((xs - xs[pi]) * (ys[ni] - ys[pi]) - (xs[ni] - xs[pi]) * (ys - ys[pi]))
        interior = mask & (idx != first) & (idx != final)
        return jnp.where(interior, jnp.log(jnp.maximum(a, 1e-30)), jnp.inf), pi, ni

    def excess_cut(la, count):
        """About the (count - capacity)-th smallest log area (-inf if none must go), by
        bisection: sorting is slow on CPU, and a cap needs no exact rank."""
        n_out = count - capacity
        finite = jnp.isfinite(la)
        lo = jnp.min(jnp.where(finite, la, jnp.inf)) - 1e-3
        hi = jnp.max(jnp.where(finite, la, -jnp.inf)) + 1e-3

        def halve(_, bounds):
            lo, hi = bounds
            mid = (lo + hi) / 2
            enough = jnp.sum(finite & (la <= mid)) >= n_out
            return jnp.where(enough, lo, mid), jnp.where(enough, mid, hi)

        _, hi = jax.lax.fori_loop(0, 20, halve, (lo, hi))
        return jnp.where(n_out > 0, hi, -jnp.inf)

    # a threshold <= 0 removes nothing below it (log 0 = -inf)
    log_threshold = jnp.where(threshold > 0, jnp.log(jnp.maximum(threshold, 1e-30)), -jnp.inf)

    def one_round(i, carry):
        mask, count = carry
        la, pi, ni = areas(mask)
        below_prev = (la < la[pi]) | ((la == la[pi]) & (idx < pi)) | (pi == idx)
        below_next = (la < la[ni]) | ((la == la[ni]) & (idx < ni)) | (ni == idx)
        cut = jnp.where(i >= PRUNE_ROUNDS, excess_cut(la, count), -jnp.inf)
        # the last round enforces the cap alone, on every point at or below the cut
        last = i == last_round
        small = jnp.where(last, la <= cut, (la < log_threshold) | (la <= cut))
        drop = ((below_prev & below_next) | last) & jnp.isfinite(la) & small
        return mask & ~drop, count - jnp.sum(drop)

    mask, _ = jax.lax.fori_loop(0, last_round + 1, one_round, (keep, jnp.sum(keep)))
    px, py, count = _pad_from_mask(xs, ys, mask, capacity)
    return normalize(PWL(px, py, count, circular))


def mixture(f: PWL, g: PWL, p: jax.Array, threshold: float = 1e-5) -> PWL:
    """(1 - p) f + p g on the union of break points (seed 5-6), pruned to f's capacity.

    Exact before pruning, since both densities are linear between the union's points.
    ``p`` is clipped to [0, 1].
    """
    if f.circular != g.circular:
        raise ValueError("mixture: both densities must be circular or both linear")
    p = jnp.clip(p, 0.0, 1.0)
    xs = jnp.sort(jnp.concatenate([f.xs, g.xs]))
    ys = (1 - p) * evaluate(f, xs) + p * evaluate(g, xs)
    keep = jnp.ones(xs.shape, bool)
    return prune(xs, ys, keep, f.capacity, threshold, f.circular)


def _cdf_window_integral(fx, fy, a, b):
    """Integral of the CDF F of the (unnormalized) PWL (fx, fy) over [a, b], b >= a.

    a, b: (...,). Expanded in each segment about the window's own start, so the result
    keeps its precision however far the window lies from the support's start.
    """
    x0, x1, y0, y1 = fx[:-1], fx[1:], fy[:-1], fy[1:]
    w = x1 - x0
    s = jnp.where(w > 0, (y1 - y0) / jnp.where(w > 0, w, 1.0), 0.0)
    cdf0 = jnp.concatenate([jnp.zeros(1), jnp.cumsum(w * (y0 + y1) / 2)])  # F at fx
    a_, b_ = a[..., None], b[..., None]
    lo = jnp.clip(a_, x0, x1)
    hi = jnp.clip(b_, x0, x1)
    span = hi - lo
    d = lo - x0
    f_lo = cdf0[:-1] + y0 * d + s * d**2 / 2
    dens_lo = y0 + s * d
    inside = jnp.sum(f_lo * span + dens_lo * span**2 / 2 + s * span**3 / 6, axis=-1)
    beyond = jnp.maximum(b - jnp.maximum(a, fx[-1]), 0.0) * cdf0[-1]
    return inside + beyond


def _convolve_exact(fx, fy, g: PWL, t):
    """(f * g)(t) exactly, for PWL f = (fx, fy) and PWL g; t: (K,).

    Integration by parts: f*g(t) = g(z0) F(t-z0) - g(zn) F(t-zn) + sum_j m_j int F,
    with m_j the slope of g on segment j and the integral of the CDF F over
    [t - z_{j+1}, t - z_j].
    """
    z0, z1, g0, g1 = _segments(g)
    w = z1 - z0
    m = jnp.where(w > 0, (g1 - g0) / jnp.where(w > 0, w, 1.0), 0.0)
    win = _cdf_window_integral(fx, fy, t[:, None] - z1[None], t[:, None] - z0[None])
    body = jnp.sum(m[None] * win, axis=1)
    ends = g.ys[0] * _cdf_at(fx, fy, t - g.xs[0]) - g.ys[-1] * _cdf_at(fx, fy, t - g.xs[-1])
    return body + ends


def _cdf_at(fx, fy, u):
    """CDF of the PWL (fx, fy) at u (any shape)."""
    x0, x1, y0, y1 = fx[:-1], fx[1:], fy[:-1], fy[1:]
    w = x1 - x0
    s = jnp.where(w > 0, (y1 - y0) / jnp.where(w > 0, w, 1.0), 0.0)
    d = jnp.clip(u[..., None], x0, x1) - x0
    return jnp.sum(y0 * d + s * d**2 / 2, axis=-1)


def _periodic_extension(d: PWL):
    """Three copies of a circular density on [-3 pi, 3 pi], as plain arrays."""
    fx = jnp.concatenate([d.xs - TWO_PI, d.xs, d.xs + TWO_PI])
    return fx, jnp.tile(d.ys, 3)


def convolve(f: PWL, g: PWL, threshold: float = 1e-5, subdivide: int = 2):
    """Density of X + D for independent X ~ f, D ~ g (the movement update, seed 5.3).

    The exact convolution of two PWL densities is piecewise cubic with knots at the
    sums of break points. It is evaluated exactly at those sums and at ``subdivide - 1``
    evenly spaced points between consecutive sums, joined linearly and pruned to f's
    capacity. For a circular f the result wraps (g must be linear and
    narrower than 2 pi). Returns (density, l1_error): the L1 distance between the
    result and the exact convolution, by Simpson's rule on each output segment.
    (The issue calls the exact result piecewise quadratic; linear times linear
    integrates to cubic pieces, which is what is evaluated here.)
    """
    if g.circular:
        raise ValueError("convolve: the increment density g must be linear")
    fx, fy = _periodic_extension(f) if f.circular else (f.xs, f.ys)
    t = (f.xs[:, None] + g.xs[None, :]).reshape(-1)
    if f.circular:
        t = jnp.concatenate([wrap_angle(t), jnp.array([-PI, PI])])
    t = jnp.sort(t)
    frac = jnp.arange(subdivide) / subdivide
    t = jnp.concatenate([(t[:-1, None] + frac * (t[1:] - t[:-1])[:, None]).reshape(-1), t[-1:]])
    vals = jnp.maximum(_convolve_exact(fx, fy, g, t), 0.0)
    out = prune(t, vals, jnp.ones(t.shape, bool), f.capacity, threshold, f.circular)
    # L1 error against the exact convolution, Simpson on |difference| per segment
    x0, x1 = out.xs[:-1], out.xs[1:]
    probes = jnp.stack([x0, (3 * x0 + x1) / 4, (x0 + x1) / 2, (x0 + 3 * x1) / 4, x1], -1)
    exact = _convolve_exact(fx, fy, g, probes.reshape(-1)).reshape(probes.shape)
    diff = jnp.abs(exact - evaluate(out, probes))
    simpson = (diff[:, 0] + 4 * diff[:, 1] + 2 * diff[:, 2] + 4 * diff[:, 3] + diff[:, 4]) / 12
    inner = jnp.sum((x1 - x0) * simpson)
    # No mass is lost outside: the extreme sums x_0 + z_0 and x_n + z_m are candidate
    # points and pruning keeps the end points, so the supports agree.
    return out, inner


def triangle(center: jax.Array, halfwidth: jax.Array, capacity: int) -> PWL:
    """Triangular density (linear), peak at ``center``, zero at center +- halfwidth.

    Its variance is halfwidth**2 / 6, so halfwidth = sqrt(6) sigma matches a Gaussian.
    """
    h = jnp.maximum(halfwidth, 1e-6)
    xs = jnp.stack([center - h, center, center + h])
    ys = jnp.stack([jnp.zeros_like(h), 1.0 / h, jnp.zeros_like(h)])
    return from_points(xs, ys, capacity)


def uniform(lo: float, hi: float, capacity: int, ramp: float = 0.01) -> PWL:
    """Flat density on [lo, hi] with linear ramps of width ``ramp`` inside each end."""
    xs = jnp.array([lo, lo + ramp, hi - ramp, hi], jnp.float32)
    ys = jnp.array([0.0, 1.0, 1.0, 0.0], jnp.float32)
    return normalize(from_points(xs, ys, capacity))


def uniform_circular(capacity: int) -> PWL:
    """Flat density on [-pi, pi]."""
    ys = jnp.full((2,), 1.0 / TWO_PI, jnp.float32)
    return from_points(jnp.array([-PI, PI]), ys, capacity, circular=True)


def sum_of_triangles(centers: jax.Array, halfwidths: jax.Array, weights: jax.Array,
                     capacity: int, circular: bool = False, threshold: float = 1e-5) -> PWL:
    """Mixture of K triangles (weights >= 0, K,) as a normalized PWL, pruned to capacity.

    The sum is linear between the triangles' own 3K break points, so it is exact
    there. For a circular density the triangles wrap (halfwidths < pi). If every weight
    is zero the result is flat (see ``normalize``): callers mix it in with belief 0.
    """
    h = jnp.clip(halfwidths, 1e-6, PI * 0.99 if circular else jnp.inf)
    c = wrap_angle(centers) if circular else centers
    t = jnp.concatenate([c - h, c, c + h])
    if circular:
        t = jnp.concatenate([wrap_angle(t), jnp.array([-PI, PI])])
    t = jnp.sort(t)
    dist = t[:, None] - c[None, :]
    if circular:
        dist = wrap_angle(dist)
    vals = jnp.sum(weights * jnp.maximum(0.0, 1 - jnp.abs(dist) / h) / h, axis=-1)
    return prune(t, vals, jnp.ones(t.shape, bool), capacity, threshold, circular)
