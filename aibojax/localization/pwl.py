"""Piecewise-linear probability densities of fixed capacity (report section 5.3).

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

Nothing here searches or loops on data: a density is evaluated by comparing against
every segment (densities are short), and pruning runs a fixed number of unrolled
rounds. So a vmapped batch runs in lockstep, without a GPU kernel per loop trip or a
robot waiting for the slowest one.
"""

from __future__ import annotations

import math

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
    # compare against every segment instead of a binary search: the search is a
    # loop (a GPU waits on it) and the densities are short
    x0, x1, y0, y1 = _segments(d)
    w = x1 - x0
    s = jnp.where(w > 0, (y1 - y0) / jnp.where(w > 0, w, 1.0), 0.0)
    u = x[..., None]
    inside = (u >= x0) & (u < x1)
    value = jnp.sum(jnp.where(inside, y0 + (u - x0) * s, 0.0), axis=-1)
    return value + jnp.where(x == d.xs[-1], d.ys[-1], 0.0)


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


THRESHOLD_ROUNDS = 3  # rounds of removal below the area threshold
CAP_ROUNDS = 3  # rounds of removal of the smallest areas while over capacity
CUT_WAYS = 4  # levels tested at once by a step of the CPU's search for the cap's cut
CUT_STEPS = 6  # steps of that search: CUT_WAYS**CUT_STEPS = 4096 levels


def _cut_by_rank(la: jax.Array, capacity: int) -> jax.Array:
    """The (capacity - 1)-th largest of ``la`` (finite or -inf), -inf if there are fewer
    finite ones: one ``top_k``, exact."""
    return jax.lax.top_k(la, capacity - 1)[0][-1]


def _cut_by_search(la: jax.Array, capacity: int) -> jax.Array:
    """The same cut from above, within 1/4096 of the range of the finite ``la``: a
    search whose every step counts the values at or below ``CUT_WAYS`` levels at once."""
    finite = jnp.isfinite(la)
    n_out = jnp.sum(finite) - (capacity - 2)
    lo = jnp.min(jnp.where(finite, la, jnp.inf)) - 1e-3
    hi = jnp.max(la) + 1e-3
    levels = jnp.arange(1, CUT_WAYS + 1, dtype=la.dtype)[:, None] / CUT_WAYS
    for _ in range(CUT_STEPS):
        step = hi - lo
        below = jnp.sum(jnp.where(finite & (la <= lo + step * levels), 1.0, 0.0), axis=-1)
        j = jnp.sum(below < n_out)  # levels with too few at or below them
        lo, hi = lo + step * j / CUT_WAYS, lo + step * (j + 1) / CUT_WAYS
    return jnp.where(n_out > 0, hi, -jnp.inf)


def _cap_cut(la: jax.Array, capacity: int) -> jax.Array:
    """The log area at or below which interior points must go for at most ``capacity``
    points to remain (-inf if none must), the two end points staying: the
    (capacity - 1)-th largest finite one.

    la: (K,) log areas, inf where not an interior point. A GPU takes the exact rank
    from one ``top_k`` (a sort kernel); a CPU sorts slowly, so there a short search
    finds it from above, within 1/4096 of the range (a cap needs no exact rank).
    """
    if la.shape[0] < capacity:
        return jnp.float32(-jnp.inf)
    la = jnp.where(jnp.isfinite(la), la, -jnp.inf)
    return jax.lax.platform_dependent(la, cpu=lambda a: _cut_by_search(a, capacity),
                                      default=lambda a: _cut_by_rank(a, capacity))


def _compact(xs: jax.Array, ys: jax.Array, mask: jax.Array, capacity: int):
    """The points where ``mask`` (sorted by x) moved to the front of ``capacity`` slots and
    padded with the last of them; at most ``capacity`` are kept. Returns (xs, ys, count).
    The kept indices come from one ``top_k`` and a gather (no scatter)."""
    k = xs.shape[0]
    idx = jnp.arange(k)
    order = jnp.where(mask, -idx, -k - idx).astype(jnp.float32)  # kept first, in order
    src = jax.lax.top_k(order, min(capacity, k))[1]
    src = jnp.concatenate([src, jnp.full(max(capacity - k, 0), src[-1], src.dtype)])
    count = jnp.minimum(jnp.sum(mask), capacity).astype(jnp.int32)
    src = jnp.where(jnp.arange(capacity) < count, src, src[count - 1])
    return xs[src], ys[src], count


def _prune_front(xs: jax.Array, ys: jax.Array, count: jax.Array, capacity: int,
                 threshold: float) -> PWL:
    """``prune`` of the first ``count`` points (sorted by x; the rest unused, any x).

    Each kept point links to its kept neighbours; a round drops points no two of which
    are neighbours, so a link to a dropped point moves on one step (a gather), where a
    search over the mask would be a scan per round.
    """
    k = xs.shape[0]
    idx = jnp.arange(k)
    final = count - 1
    mask = idx < count
    prev = jnp.maximum(idx - 1, 0)  # the end points link to themselves
    nxt = jnp.minimum(idx + 1, final)
    points = jnp.stack([xs, ys], -1)  # gathered by rows: one gather per neighbour

    def log_areas(mask, prev, nxt):
        """Log triangle area of each kept interior point, inf elsewhere."""
        (xp, yp), (xn, yn) = points[prev].T, points[nxt].T
        a = 0.5 * jnp.abs((xs - xp) * (yn - yp) - (xn - xp) * (ys - yp))
        interior = mask & (idx > 0) & (idx < final)
        return jnp.where(interior, jnp.log(jnp.maximum(a, 1e-30)), jnp.inf)

    def independent(small, mask, prev, nxt, parity):
        """The ``small`` points of one rank parity among the kept ones, and those whose
        kept neighbours are not small: no two are neighbours, and in a run of small
        points every other one goes (local minima of the area would take one a run
        where areas change monotonically, as on a smooth density sampled densely)."""
        rank = jnp.cumsum(mask)
        lone = ~(small[prev] & (prev != idx)) & ~(small[nxt] & (nxt != idx))
        return small & ((rank % 2 == parity) | lone)

    # a threshold <= 0 removes nothing below it (log 0 = -inf)
    log_threshold = jnp.where(threshold > 0, jnp.log(jnp.maximum(threshold, 1e-30)), -jnp.inf)
    for i in range(THRESHOLD_ROUNDS + CAP_ROUNDS + 1):
        la = log_areas(mask, prev, nxt)
        if i == THRESHOLD_ROUNDS + CAP_ROUNDS:
            # the last round enforces the cap alone, on every point at or below the cut
            mask = mask & ~(jnp.isfinite(la) & (la <= _cap_cut(la, capacity)))
            break
        small = la < log_threshold
        if i >= THRESHOLD_ROUNDS:
            small = small | (la <= _cap_cut(la, capacity))
        drop = independent(small & jnp.isfinite(la), mask, prev, nxt, i % 2)
        mask = mask & ~drop
        # a link to a dropped point takes that point's link (one gather each way)
        moved_prev = jnp.where(drop, prev, -1)[prev]
        moved_next = jnp.where(drop, nxt, -1)[nxt]
        prev = jnp.where(moved_prev >= 0, moved_prev, prev)
        nxt = jnp.where(moved_next >= 0, moved_next, nxt)
    px, py, n = _compact(xs, ys, mask, capacity)
    return normalize(PWL(px, py, n, circular=False))


def prune(xs: jax.Array, ys: jax.Array, keep: jax.Array, capacity: int,
          threshold: float, circular: bool = False) -> PWL:
    """Drop middle points of small triangles and cap the count (report section 5.3).

    xs, ys, keep: (K,) candidate points sorted by x and a mask of the usable ones.
    The area of the triangle a point makes with its two neighbours is exactly the L1
    change its removal makes. A round removes, at once, small interior points no two of
    which are neighbours (so their areas add up): every other one of each run of small
    points, by rank among the kept points. Small is below ``threshold`` in
    ``THRESHOLD_ROUNDS`` rounds, then, while over ``capacity``, below the threshold or
    among the smallest that must go in ``CAP_ROUNDS`` more. Points still over capacity
    after that go by smallest area in one last round. End points are never removed; the
    count never grows.
    The rounds are unrolled and every trip count is fixed, so under vmap no robot waits
    for another and a GPU runs each round as a few fused kernels, with no loop.
    Returns a normalized PWL of the given capacity.
    """
    k = xs.shape[0]
    xs, ys, count = _compact(xs, ys, keep, k)
    return _prune_front(xs, ys, count, capacity, threshold).replace(circular=circular)


@struct.dataclass
class Candidates:
    """Candidate break points of a density before pruning, in any order.

    t: (K,) positions (radians in [-pi, pi] if circular); values: (K,) the density at
    t; keep: (K,) bool, the usable ones. ``simplify`` sorts and prunes them.
    """

    t: jax.Array
    values: jax.Array
    keep: jax.Array
    circular: bool = struct.field(pytree_node=False, default=False)


def _sort_and_prune(c: Candidates, capacity: int, threshold: float) -> PWL:
    # unusable points sort last, at +inf, past the count: pruning never reads them
    t, values = jax.lax.sort((jnp.where(c.keep, c.t, jnp.inf), c.values), num_keys=1)
    count = jnp.sum(c.keep).astype(jnp.int32)
    return _prune_front(t, values, count, capacity, threshold).replace(circular=c.circular)


def simplify(candidates, capacity: int, threshold: float = 1e-5) -> list[PWL]:
    """Densities of ``capacity`` points from candidate sets (a sequence of
    ``Candidates``, each of shape (..., K_i)), sorted and pruned as one batch.

    Sorting and pruning are a chain of small dependent steps; stacking every set (x, y
    and the heading) into one batch runs the chain once, not once per set. Returns a
    list of normalized PWLs with the leading shapes of the candidates.
    """
    k = max(c.t.shape[-1] for c in candidates)

    def flat(a, fill):
        a = a.reshape(-1, a.shape[-1])
        return jnp.pad(a, ((0, 0), (0, k - a.shape[-1])), constant_values=fill)

    t = jnp.concatenate([flat(c.t, 0.0) for c in candidates])
    values = jnp.concatenate([flat(c.values, 0.0) for c in candidates])
    keep = jnp.concatenate([flat(c.keep, False) for c in candidates])
    out = jax.vmap(lambda *a: _sort_and_prune(Candidates(*a), capacity, threshold))(
        t, values, keep)
    densities, start = [], 0
    for c in candidates:
        shape = c.t.shape[:-1]
        n = math.prod(shape)
        part = jax.tree.map(lambda a, s=start, n=n, shape=shape: a[s:s + n].reshape(
            *shape, *a.shape[1:]), out)
        densities.append(part.replace(circular=c.circular))
        start += n
    return densities


def _valid(d: PWL) -> jax.Array:
    return jnp.arange(d.capacity) < d.count


def mixture(f: PWL, g: PWL, p: jax.Array, threshold: float = 1e-5) -> PWL:
    """(1 - p) f + p g on the union of break points (report's equation 5-6), pruned to f's capacity.

    Exact before pruning, since both densities are linear between the union's points.
    ``p`` is clipped to [0, 1].
    """
    if f.circular != g.circular:
        raise ValueError("mixture: both densities must be circular or both linear")
    p = jnp.clip(p, 0.0, 1.0)
    xs = jnp.concatenate([f.xs, g.xs])
    ys = (1 - p) * evaluate(f, xs) + p * evaluate(g, xs)
    keep = jnp.concatenate([_valid(f), _valid(g)])
    return simplify([Candidates(xs, ys, keep, f.circular)], f.capacity, threshold)[0]


def _triangles(centers, halfwidths, circular: bool):
    """Centres (wrapped if circular) and halfwidths (K,) clipped to a usable range."""
    h = jnp.clip(halfwidths, 1e-6, PI * 0.99 if circular else jnp.inf)
    return (wrap_angle(centers) if circular else centers), h


def _triangle_sum(t, centers, halfwidths, weights, circular: bool):
    """sum_k weights_k * triangle_k(t) for unit-mass triangles; t (M,), the rest (K,)."""
    dist = t[:, None] - centers[None, :]
    if circular:
        dist = wrap_angle(dist)
    return jnp.sum(weights * jnp.maximum(0.0, 1 - jnp.abs(dist) / halfwidths) / halfwidths,
                   axis=-1)


def _triangle_points(c, h, circular: bool):
    t = jnp.concatenate([c - h, c, c + h])
    if circular:
        t = jnp.concatenate([wrap_angle(t), jnp.array([-PI, PI])])
    return t


def triangle_mixture_candidates(f: PWL, centers: jax.Array, halfwidths: jax.Array,
                                weights: jax.Array, p: jax.Array) -> Candidates:
    """Candidates of (1 - p) f + p s, s the weighted mixture of K unit-mass triangles
    (the sensor density of the report's equation 5-6): exact at the union of break
    points. See ``mix_triangles``."""
    c, h = _triangles(centers, halfwidths, f.circular)
    w = jnp.maximum(weights, 0.0)
    total = jnp.sum(w)
    p = jnp.where(total > 0, jnp.clip(p, 0.0, 1.0), 0.0)
    tri = _triangle_points(c, h, f.circular)
    t = jnp.concatenate([f.xs, tri])
    values = ((1 - p) * evaluate(f, t)
              + p * _triangle_sum(t, c, h, w / jnp.maximum(total, 1e-30), f.circular))
    keep = jnp.concatenate([_valid(f), jnp.ones(tri.shape, bool)])
    return Candidates(t, values, keep, f.circular)


def mix_triangles(f: PWL, centers: jax.Array, halfwidths: jax.Array, weights: jax.Array,
                  p: jax.Array, threshold: float = 1e-5) -> PWL:
    """(1 - p) f + p s, s the weighted mixture of K unit-mass triangles (the sensor
    density of the report's equation 5-6), on the union of break points, pruned to f's capacity.

    centers, halfwidths, weights: (K,), weights >= 0 (normalized here). The sensor
    density is built and mixed in one pass, so its break points are never pruned twice.
    Without positive weight, f comes back (pruned). ``p`` is clipped to [0, 1].
    """
    cand = triangle_mixture_candidates(f, centers, halfwidths, weights, p)
    return simplify([cand], f.capacity, threshold)[0]


def sum_of_triangles(centers: jax.Array, halfwidths: jax.Array, weights: jax.Array,
                     capacity: int, circular: bool = False, threshold: float = 1e-5) -> PWL:
    """Mixture of K triangles (weights >= 0, K,) as a normalized PWL, pruned to capacity.

    The sum is linear between the triangles' own 3K break points, so it is exact
    there. For a circular density the triangles wrap (halfwidths < pi). If every weight
    is zero the result is flat (see ``normalize``).
    """
    c, h = _triangles(centers, halfwidths, circular)
    t = _triangle_points(c, h, circular)
    cand = Candidates(t, _triangle_sum(t, c, h, weights, circular), jnp.ones(t.shape, bool),
                      circular)
    return simplify([cand], capacity, threshold)[0]


# Convolution with a triangle. A PWL f that vanishes at its ends (or wraps) is
# sum_i k_i ramp(x - x_i), with k_i the change of slope at break point i, so
# f * g = sum_i k_i (ramp * g)(t - x_i). For g the unit triangle of halfwidth h centred
# at c, (ramp * g)(u + c) = max(u, 0) + (h - |u|)_+^3 / (6 h^2): the convolution is f
# shifted by c plus a cubic bump at every kink. Each term is local, so no cumulative
# integral loses its precision far from the support, and the cost is K points x N kinks.
# candidates per kink, in halfwidths: denser where the bump bends most (near the kink);
# its L1 error stays below 1e-2 at 64 points (tests/test_localization_pwl.py)
CONVOLUTION_OFFSETS = (-1.0, -0.55, -0.2, 0.2, 0.55, 1.0)


def _kinks(d: PWL) -> jax.Array:
    """Change of slope (N,) at each break point, density per unit x squared; zero on
    padding. For a circular density, point 0 takes the wrap and count - 1 (the same
    angle) none."""
    x0, x1, y0, y1 = _segments(d)
    w = x1 - x0
    s = jnp.where(w > 0, (y1 - y0) / jnp.where(w > 0, w, 1.0), 0.0)
    zero = jnp.zeros(1, s.dtype)
    after = jnp.concatenate([s, zero])
    if d.circular:
        before = jnp.concatenate([s[d.count - 2][None], s])
        return jnp.where(jnp.arange(d.capacity) < d.count - 1, after - before, 0.0)
    return after - jnp.concatenate([zero, s])


def _convolved(f: PWL, kinks: jax.Array, center, h, t: jax.Array) -> jax.Array:
    """(f * triangle(center, h))(t), exactly; t any shape."""
    u = t[..., None] - center - f.xs
    if f.circular:
        u = wrap_angle(u)
    bump = jnp.maximum(h - jnp.abs(u), 0.0) ** 3 / (6 * h * h)
    return evaluate(f, t - center) + jnp.sum(kinks * bump, axis=-1)


def _convolution_halfwidth(f: PWL, halfwidth):
    return jnp.clip(halfwidth, 1e-6, PI * 0.99 if f.circular else jnp.inf)


def convolution_candidates(f: PWL, center: jax.Array, halfwidth: jax.Array) -> Candidates:
    """Candidates of the density of X + D, X ~ f, D ~ the unit triangle (center,
    halfwidth): the exact convolution at every kink shifted by ``center +
    CONVOLUTION_OFFSETS * halfwidth``. See ``convolve``."""
    h = _convolution_halfwidth(f, halfwidth)
    offsets = jnp.asarray(CONVOLUTION_OFFSETS, f.xs.dtype)
    t = (f.xs[:, None] + center + h * offsets).reshape(-1)
    keep = jnp.repeat(_valid(f), offsets.shape[0])
    if f.circular:
        t = jnp.concatenate([wrap_angle(t), jnp.array([-PI, PI])])
        keep = jnp.concatenate([keep, jnp.ones(2, bool)])
    values = _convolved(f, _kinks(f), center, h, t)
    if not f.circular:
        values = jnp.maximum(values, 0.0)  # rounding below zero far out in the tails
    return Candidates(t, values, keep, f.circular)


def convolve(f: PWL, center: jax.Array, halfwidth: jax.Array, threshold: float = 1e-5) -> PWL:
    """Density of X + D for X ~ f and D ~ the unit triangle (center, halfwidth), the
    movement update of report section 5.3.

    The exact convolution is piecewise cubic (the report's "parand-segment" function);
    it is evaluated exactly at every kink shifted by ``center + CONVOLUTION_OFFSETS *
    halfwidth``, joined linearly and pruned to f's capacity. For a circular f the
    result wraps (halfwidth < pi). Its L1 distance to the exact convolution is
    ``convolution_error``. The supports agree: the extreme candidates carry zero and
    pruning keeps end points.
    """
    return simplify([convolution_candidates(f, center, halfwidth)], f.capacity, threshold)[0]


def convolution_error(f: PWL, center: jax.Array, halfwidth: jax.Array, out: PWL) -> jax.Array:
    """L1 distance between ``out`` and the exact convolution of f with the triangle,
    by Simpson's rule on each of out's segments (where both are continuous)."""
    h = _convolution_halfwidth(f, halfwidth)
    x0, x1 = out.xs[:-1], out.xs[1:]
    probes = jnp.stack([x0, (3 * x0 + x1) / 4, (x0 + x1) / 2, (x0 + 3 * x1) / 4, x1], -1)
    exact = _convolved(f, _kinks(f), center, h, probes)
    diff = jnp.abs(exact - evaluate(out, probes))
    simpson = (diff[:, 0] + 4 * diff[:, 1] + 2 * diff[:, 2] + 4 * diff[:, 3] + diff[:, 4]) / 12
    return jnp.sum((x1 - x0) * simpson)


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
