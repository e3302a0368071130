"""Piecewise-linear densities against dense-grid NumPy references (float64)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.signal import fftconvolve

from aibojax.localization import pwl

CAP = 64  # the L1 <= 1e-2 bound of the issue holds for convolutions at 64 points
BATCH = 12
PI = np.pi
L1_TOL = 1e-2
MASS_TOL = 1e-6


def _random_points(rng, k, lo, hi, circular=False):
    """k sorted break points on [lo, hi] with zero ends (equal ends if circular)."""
    xs = np.sort(rng.uniform(lo, hi, k))
    xs[0], xs[-1] = lo, hi
    ys = rng.uniform(0.0, 1.0, k) ** 2
    if circular:
        ys[-1] = ys[0]
    else:
        ys[0] = ys[-1] = 0.0
    return xs, ys


def _batch(rng, k, lo, hi, circular=False, capacity=CAP):
    pts = [_random_points(rng, k, lo, hi, circular) for _ in range(BATCH)]
    xs = np.stack([p[0] for p in pts])
    ys = np.stack([p[1] for p in pts])
    return jax.vmap(lambda x, y: pwl.normalize(pwl.from_points(x, y, capacity, circular)))(
        jnp.asarray(xs), jnp.asarray(ys))


def _on_grid(d: pwl.PWL, grid: np.ndarray, i: int) -> np.ndarray:
    """Density i of a batched PWL on a grid, by NumPy interpolation (zero outside)."""
    xs, ys = np.asarray(d.xs[i], np.float64), np.asarray(d.ys[i], np.float64)
    return np.interp(grid, xs, ys, left=0.0, right=0.0)


def _mass(d: pwl.PWL, i: int) -> float:
    """Exact float64 integral of density i from its break points."""
    xs, ys = np.asarray(d.xs[i], np.float64), np.asarray(d.ys[i], np.float64)
    return float(np.sum(np.diff(xs) * (ys[1:] + ys[:-1]) / 2))


def _assert_unit_mass(d: pwl.PWL):
    for i in range(d.xs.shape[0]):
        assert abs(_mass(d, i) - 1.0) <= MASS_TOL, (i, _mass(d, i))


GRID = np.linspace(-6.0, 6.0, 60001)
DX = GRID[1] - GRID[0]
CGRID = np.linspace(-PI, PI, 40001)[:-1]  # periodic: -pi included, pi is the same point
CDX = 2 * PI / CGRID.size


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def linear(rng):
    return _batch(rng, 10, -2.0, 1.5)


@pytest.fixture(scope="module")
def other(rng):
    return _batch(rng, 8, -1.0, 2.5)


@pytest.fixture(scope="module")
def circular(rng):
    return _batch(rng, 9, -PI, PI, circular=True)


_moments = jax.jit(jax.vmap(lambda d: (pwl.integrate(d), pwl.mean(d), pwl.variance(d),
                                       pwl.mode(d))))
_mixture = jax.jit(jax.vmap(pwl.mixture))


@jax.jit
@jax.vmap
def _convolve(f, g):
    """Convolution with the triangle g (3 points) and its reported L1 error."""
    c, h = g.xs[1], g.xs[2] - g.xs[1]
    out = pwl.convolve(f, c, h)
    return out, pwl.convolution_error(f, c, h, out)


def test_moments_match_grid(linear):
    mass, mean, var, mode = _moments(linear)
    for i in range(BATCH):
        f = _on_grid(linear, GRID, i)
        m = np.sum(f) * DX
        mu = np.sum(GRID * f) * DX / m
        assert abs(float(mass[i]) - 1.0) <= MASS_TOL
        assert abs(float(mean[i]) - mu) <= 1e-4
        assert abs(float(var[i]) - np.sum((GRID - mu) ** 2 * f) * DX / m) <= 1e-4
        peak = np.interp(float(mode[i]), np.asarray(linear.xs[i]), np.asarray(linear.ys[i]))
        assert peak >= f.max() - 1e-6  # no grid point is higher than the mode


def test_circular_moments_match_grid(circular):
    mass, mean, var, _ = _moments(circular)
    for i in range(BATCH):
        f = _on_grid(circular, CGRID, i)
        z = np.sum(f * np.exp(1j * CGRID)) * CDX
        assert abs(float(mass[i]) - 1.0) <= MASS_TOL
        assert abs(np.angle(np.exp(1j * (float(mean[i]) - np.angle(z))))) <= 1e-3
        assert abs(float(var[i]) - (-2 * np.log(abs(z)))) <= 1e-3


def test_mixture_matches_grid_and_keeps_unit_mass(linear, other):
    p = jnp.linspace(0.0, 1.0, BATCH)
    mixed = _mixture(linear, other, p)
    _assert_unit_mass(mixed)
    for i in range(BATCH):
        ref = (1 - p[i]) * _on_grid(linear, GRID, i) + p[i] * _on_grid(other, GRID, i)
        l1 = np.sum(np.abs(_on_grid(mixed, GRID, i) - ref)) * DX
        assert l1 <= L1_TOL, (i, l1)


_mix_triangles = jax.jit(jax.vmap(pwl.mix_triangles))


@pytest.mark.parametrize("circ", [False, True])
def test_mixing_in_triangles_matches_grid(linear, circular, rng, circ):
    """(1 - p) f + p (weighted triangles), as the sensor update mixes its percepts."""
    f, grid, dx = (circular, CGRID, CDX) if circ else (linear, GRID, DX)
    k = 6
    centers = rng.uniform(-3.0, 3.0, (BATCH, k))
    half = rng.uniform(0.02, 0.6, (BATCH, k))
    weights = rng.uniform(0.0, 1.0, (BATCH, k)) * (rng.uniform(size=(BATCH, k)) < 0.7)
    p = np.linspace(0.0, 1.0, BATCH)
    mixed = _mix_triangles(f, *(jnp.asarray(a, jnp.float32) for a in (centers, half, weights, p)))
    _assert_unit_mass(mixed)
    for i in range(BATCH):
        dist = grid[:, None] - centers[i]
        if circ:
            dist = (dist + PI) % (2 * PI) - PI
        tri = np.maximum(0.0, 1 - np.abs(dist) / half[i]) / half[i]
        total = weights[i].sum()
        share = p[i] if total > 0 else 0.0
        sensor = tri @ weights[i] / total if total > 0 else 0.0
        ref = (1 - share) * _on_grid(f, grid, i) + share * sensor
        l1 = np.sum(np.abs(_on_grid(mixed, grid, i) - ref)) * dx
        assert l1 <= L1_TOL, (i, l1)


def test_mixture_clips_belief(linear, other):
    """p outside [0, 1] (a negative belief) is clipped: -1 keeps f, 2 gives g."""
    low = _mixture(linear, other, jnp.full(BATCH, -1.0))
    high = _mixture(linear, other, jnp.full(BATCH, 2.0))
    for i in range(BATCH):
        for got, want in ((low, linear), (high, other)):
            l1 = np.sum(np.abs(_on_grid(got, GRID, i) - _on_grid(want, GRID, i))) * DX
            assert l1 <= 1e-3


def _increments(rng):
    """Odometry increments as the movement update makes them: triangles (3 points)."""
    centre = rng.uniform(-0.3, 0.3, BATCH)
    half = rng.uniform(0.02, 0.3, BATCH)
    return jax.vmap(lambda c, h: pwl.triangle(c, h, 3))(jnp.asarray(centre, jnp.float32),
                                                      jnp.asarray(half, jnp.float32))


def test_convolution_matches_grid_and_reports_its_error(linear, rng):
    g = _increments(rng)
    out, err = _convolve(linear, g)
    _assert_unit_mass(out)
    for i in range(BATCH):
        ref = fftconvolve(_on_grid(linear, GRID, i), _on_grid(g, GRID, i), "same") * DX
        l1 = np.sum(np.abs(_on_grid(out, GRID, i) - ref)) * DX
        assert l1 <= L1_TOL, (i, l1)
        # the reported L1 error is the distance to the exact convolution
        assert float(err[i]) <= L1_TOL
        assert abs(float(err[i]) - l1) <= 2e-3, (float(err[i]), l1)


def test_circular_convolution_wraps(circular, rng):
    g = _increments(rng)
    out, err = _convolve(circular, g)
    _assert_unit_mass(out)
    j = np.arange(CGRID.size)
    lags = np.where(j < CGRID.size // 2, j * CDX, j * CDX - 2 * PI)  # lag of FFT slot j
    for i in range(BATCH):
        f = _on_grid(circular, CGRID, i)
        kernel = np.interp(lags, np.asarray(g.xs[i]), np.asarray(g.ys[i]), left=0, right=0)
        ref = np.real(np.fft.ifft(np.fft.fft(f) * np.fft.fft(kernel))) * CDX
        l1 = np.sum(np.abs(_on_grid(out, CGRID, i) - ref)) * CDX
        assert l1 <= L1_TOL, (i, l1)
        assert float(err[i]) <= L1_TOL
        ys = np.asarray(out.ys[i])
        assert abs(ys[0] - ys[int(out.count[i]) - 1]) <= 1e-3 * ys.max()  # f(-pi) = f(pi)


_prune = jax.jit(jax.vmap(pwl.prune, in_axes=(0, 0, 0, None, None)), static_argnums=(3,))


@pytest.mark.parametrize("capacity,threshold", [(8, 0.0), (16, 1e-3), (40, 1e-4)])
def test_prune_never_adds_points_and_respects_the_cap(rng, capacity, threshold):
    k = 40
    pts = [_random_points(rng, k, -1.0, 1.0) for _ in range(BATCH)]
    xs = jnp.asarray(np.stack([p[0] for p in pts]))
    ys = jnp.asarray(np.stack([p[1] for p in pts]))
    keep = jnp.asarray(rng.uniform(size=(BATCH, k)) < 0.8).at[:, 0].set(True).at[:, -1].set(True)
    out = _prune(xs, ys, keep, capacity, threshold)
    assert np.all(np.asarray(out.count) <= np.minimum(np.sum(np.asarray(keep), 1), capacity))
    assert np.all(np.asarray(out.count) >= 2)
    _assert_unit_mass(out)
    for i in range(BATCH):
        n = int(out.count[i])
        kept = np.asarray(out.xs[i][:n])
        candidates = np.asarray(xs[i])[np.asarray(keep[i])]
        assert np.all(np.isin(kept, candidates))  # only kept candidates survive
        assert kept[0] == candidates[0] and kept[-1] == candidates[-1]  # support intact
        assert np.all(np.diff(kept) >= 0)


def test_prune_removes_only_small_triangles():
    """A collinear point (area 0) goes; one of area 5e-4 > threshold stays."""
    xs = jnp.array([0.0, 0.5, 1.0, 1.5, 2.0])
    ys = jnp.array([0.0, 0.25, 0.5, 0.251, 0.0])
    out = pwl.prune(xs, ys, jnp.ones(5, bool), 5, 1e-4)
    assert np.asarray(out.xs[: int(out.count)]).tolist() == [0.0, 1.0, 1.5, 2.0]


def _visvalingam(xs, ys, capacity, threshold):
    """Sequential NumPy reference (Visvalingam-Whyatt): drop the interior point of the
    smallest triangle, one at a time, while over capacity or below the threshold."""
    x, y = list(xs), list(ys)
    while len(x) > 2:
        a = [abs((x[i] - x[i - 1]) * (y[i + 1] - y[i - 1])
                 - (x[i + 1] - x[i - 1]) * (y[i] - y[i - 1])) / 2 for i in range(1, len(x) - 1)]
        j = int(np.argmin(a))
        if len(x) <= capacity and a[j] >= threshold:
            break
        del x[j + 1], y[j + 1]
    return np.array(x), np.array(y)


def _smooth_dense(rng, k):
    """A smooth density of a few rounded bumps sampled at k points: long runs of small,
    slowly changing triangles, as after a convolution."""
    xs = np.sort(rng.uniform(-1.0, 1.0, k))
    xs[0], xs[-1] = -1.0, 1.0
    c, w, h = rng.uniform(-0.8, 0.8, 4), rng.uniform(0.05, 0.3, 4), rng.uniform(0.2, 1.0, 4)
    ys = np.sum(h * np.maximum(0.0, 1 - np.abs(xs[:, None] - c) / w) ** 2, 1)
    ys[0] = ys[-1] = 0.0
    return xs, ys / np.trapezoid(ys, xs)


def test_prune_is_close_to_sequential_removal():
    """Pruning 120 points to 32 in parallel rounds loses little against removing the
    smallest triangle one at a time: L1 to the unpruned density (grid, float64) at most
    1.6x the reference's on average and 4x on any density (rounds that took only local
    minima of the area lost about 10x on average here)."""
    rng = np.random.default_rng(3)
    k, capacity, threshold = 120, 32, 1e-4
    pts = [_smooth_dense(rng, k) for _ in range(BATCH)]
    xs = np.stack([p[0] for p in pts]).astype(np.float32)
    ys = np.stack([p[1] for p in pts]).astype(np.float32)
    out = _prune(jnp.asarray(xs), jnp.asarray(ys), jnp.ones((BATCH, k), bool), capacity,
                 threshold)
    ours, ref = [], []
    for i in range(BATCH):
        grid = np.linspace(-1.0, 1.0, 40001)
        exact = np.interp(grid, xs[i], ys[i])
        n = int(out.count[i])
        assert n <= capacity
        got = np.interp(grid, np.asarray(out.xs[i][:n], np.float64),
                        np.asarray(out.ys[i][:n], np.float64))
        rx, ry = _visvalingam(xs[i].astype(np.float64), ys[i].astype(np.float64), capacity,
                              threshold)
        ours.append(np.sum(np.abs(got - exact)) * (grid[1] - grid[0]))
        ref.append(np.sum(np.abs(np.interp(grid, rx, ry) - exact)) * (grid[1] - grid[0]))
    ours, ref = np.array(ours), np.array(ref)
    assert ours.mean() <= 1.6 * ref.mean(), (ours.mean(), ref.mean())
    assert np.all(ours <= 4 * ref + 1e-4), (ours, ref)


def test_cap_cut_is_the_rank_from_top_k_or_just_above_from_the_search():
    """The cap's cut, the (capacity - 1)-th largest finite log area (-inf if fewer), against
    NumPy's sort: exact from top_k (the GPU's way), at most 1/4096 of the range above it
    from the search (the CPU's way)."""
    rng = np.random.default_rng(5)
    capacity = 16
    la = rng.normal(-8.0, 3.0, (BATCH, 50)).astype(np.float32)
    n_finite = rng.integers(5, 50, BATCH)
    n_finite[:2] = (capacity - 2, capacity - 1)  # none or one must go
    for i, n in enumerate(n_finite):
        la[i, n:] = np.inf  # not interior points
    masked = jnp.asarray(np.where(np.isfinite(la), la, -np.inf))
    rank = np.asarray(jax.vmap(lambda a: pwl._cut_by_rank(a, capacity))(masked))
    search = np.asarray(jax.vmap(lambda a: pwl._cut_by_search(a, capacity))(masked))
    for i, n in enumerate(n_finite):
        finite = np.sort(la[i, :n])[::-1]
        if n < capacity - 1:
            assert rank[i] == -np.inf and search[i] == -np.inf
            continue
        want = finite[capacity - 2]
        assert rank[i] == want
        span = finite[0] - finite[-1] + 2e-3
        assert want <= search[i] <= want + span / 4096 * 1.01, (i, search[i], want)


_evaluate = jax.jit(jax.vmap(pwl.evaluate))


def test_theta_wraps(circular):
    """Circular densities: f(a) = f(a + 2 pi k), continuous at +-pi; wrap_angle range."""
    a = jnp.tile(jnp.linspace(-PI, PI, 50)[None], (BATCH, 1))
    base = np.asarray(_evaluate(circular, a))
    for k in (-2, 1, 3):
        np.testing.assert_allclose(np.asarray(_evaluate(circular, a + k * 2 * PI)), base,
                                   atol=1e-4)
    w = np.asarray(pwl.wrap_angle(jnp.array([PI, -PI, 3 * PI + 0.1, -0.1 - 4 * PI])))
    np.testing.assert_allclose(w, [-PI, -PI, -PI + 0.1, -0.1], atol=1e-5)


def test_heading_peak_crossing_pi_wraps():
    """A narrow heading peak at 3.0 moved by +0.5 rad lands at 3.5 - 2 pi, mass intact."""
    peak = pwl.sum_of_triangles(jnp.array([3.0]), jnp.array([0.2]), jnp.ones(1), CAP,
                                circular=True)
    # through the batched programs that the grid tests compile: an eager convolution
    # dispatches (and compiles) op by op, which takes longer than the whole file
    peaks = jax.tree.map(lambda a: jnp.broadcast_to(a, (BATCH, *a.shape)), peak)
    step = jax.vmap(lambda _: pwl.triangle(jnp.float32(0.5), jnp.float32(0.05), 3))(
        jnp.arange(BATCH))
    mass, mean, _, _ = _moments(_convolve(peaks, step)[0])
    assert float(mean[0]) == pytest.approx(3.5 - 2 * PI, abs=1e-3)
    assert float(mass[0]) == pytest.approx(1.0, abs=MASS_TOL)
    # the peak straddles +-pi at the start: both ends carry density
    assert float(pwl.evaluate(peak, jnp.float32(PI - 0.05))) > 0
    assert float(pwl.evaluate(peak, jnp.float32(-PI + 0.05))) > 0


def test_zero_mass_normalizes_to_flat():
    d = pwl.from_points(jnp.array([0.0, 1.0, 2.0]), jnp.zeros(3), 4)
    out = pwl.normalize(d)
    assert np.all(np.isfinite(np.asarray(out.ys)))
    assert float(pwl.integrate(out)) == pytest.approx(1.0, abs=MASS_TOL)


def test_from_points_rejects_bad_sizes():
    with pytest.raises(ValueError, match="capacity=3"):
        pwl.from_points(jnp.zeros(4), jnp.zeros(4), 3)
    with pytest.raises(ValueError, match="got 1"):
        pwl.from_points(jnp.zeros(1), jnp.zeros(1), 3)
