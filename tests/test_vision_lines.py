"""Line-detection building blocks against independent references: the candidate
components against scipy.ndimage.label (8-connected), the half-size reduction against a
NumPy count."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import ndimage

from aibojax.vision import lines


def test_candidate_components_equal_scipy_8_connected():
    rng = np.random.default_rng(0)
    h, w, cap = 40, 52, 1024
    comps = jax.jit(lines._candidate_components, static_argnums=(1, 2))
    for p in (0.15, 0.3):
        cand = rng.random((h, w)) < p
        idx = np.flatnonzero(cand)
        assert len(idx) <= cap
        padded = np.full(cap, h * w, np.int32)
        padded[: len(idx)] = idx
        ours = np.asarray(comps(jnp.asarray(padded), h, w))[: len(idx)]
        ref, _ = ndimage.label(cand, structure=np.ones((3, 3)))
        pairs = np.unique(np.stack([ours, ref.reshape(-1)[idx]], 1), axis=0)
        # A bijection between our component ids and scipy's labels.
        assert len(pairs) == len(np.unique(pairs[:, 0])) == len(np.unique(pairs[:, 1]))
        assert np.all(ours <= np.arange(len(idx)))  # the smallest list position


def test_candidate_components_join_a_long_winding_line():
    """A serpentine of 1,011 pixels (a line that turns back on itself ten times, as the
    field's border or a robot's outline can) is one component, as scipy says, within
    the default rounds: min-label propagation split it into 6 after 64 rounds."""
    h, w, cap = 80, 104, 1024
    cand = np.zeros((h, w), bool)
    for k, r in enumerate(range(2, 40, 4)):
        cand[r, 2:100] = True
        cand[r:r + 5, 99 if k % 2 == 0 else 2] = True
    idx = np.flatnonzero(cand)
    padded = np.full(cap, h * w, np.int32)
    padded[: len(idx)] = idx
    ours = np.asarray(jax.jit(lines._candidate_components, static_argnums=(1, 2))(
        jnp.asarray(padded), h, w))[: len(idx)]
    assert ndimage.label(cand, structure=np.ones((3, 3)))[1] == 1
    np.testing.assert_array_equal(ours, 0)


def test_reduce_half_takes_dominant_class_with_line_priority():
    rng = np.random.default_rng(1)
    classes = rng.integers(0, 9, (16, 20))
    ours = np.asarray(lines.reduce_half(jnp.asarray(classes)))
    blocks = classes.reshape(8, 2, 10, 2).transpose(0, 2, 1, 3).reshape(8, 10, 4)
    counts = np.stack([(blocks == c).sum(-1) for c in range(9)], -1)
    priority = np.array([2, 3, 1, 1, 1, 1, 1, 1, 0])  # white, then green, unknown last
    np.testing.assert_array_equal(ours, np.argmax(counts * 4 + priority, -1))


def _reference_growth(cand: np.ndarray, p: lines.LineParams):
    """Steps 3-4 of the line detector in NumPy, seed after seed as the module describes:
    (ends (S, 2, 2), counts (S,)) per seed slot."""
    h, w = cand.shape
    starts = np.zeros_like(cand)
    for c in lines.SCAN_COLUMNS:
        col = cand[:, c]
        starts[:, c] |= col & ~np.r_[False, col[:-1]]
    for r in lines.SCAN_ROWS:
        row = cand[r]
        starts[r] |= row & ~np.r_[False, row[:-1]]
    seeds = np.flatnonzero(starts)[: p.num_seeds]
    flat = np.flatnonzero(cand)
    xy = np.stack([flat % w + 0.5, flat // w + 0.5], -1)
    comp = ndimage.label(cand, structure=np.ones((3, 3)))[0].reshape(-1)[flat]

    def fit(region):
        c = xy[region].mean(0)
        d = xy[region] - c
        angle = 0.5 * np.arctan2(2 * (d[:, 0] * d[:, 1]).sum(),
                                 (d[:, 0] ** 2).sum() - (d[:, 1] ** 2).sum())
        e = np.array([np.cos(angle), np.sin(angle)])
        rel = xy - c
        return rel @ e, np.abs(rel[:, 0] * e[1] - rel[:, 1] * e[0]), c, e

    ends, counts = np.zeros((p.num_seeds, 2, 2)), np.zeros(p.num_seeds, int)
    taken = np.zeros(len(flat), bool)
    for slot, seed in enumerate(seeds):
        k = np.searchsorted(flat, seed)
        if taken[k]:
            continue
        member = (comp == comp[k]) & ~taken
        near = member & (np.linalg.norm(xy - xy[k], axis=-1) <= p.seed_radius)
        region = near
        for _ in range(p.grow_iters):
            if region.sum() < 3:
                break
            along, perp, _, _ = fit(region)
            rms = np.sqrt((perp[region] ** 2).mean())
            new = near | (member & (perp <= p.tol + 1.5 * rms)
                          & (along >= along[region].min() - p.step)
                          & (along <= along[region].max() + p.step))
            if np.array_equal(new, region):
                break
            region = new
        along, _, c, e = fit(region)
        ends[slot] = [c + along[region].min() * e, c + along[region].max() * e]
        counts[slot] = region.sum()
        taken |= region
    return ends, counts


def _line_image(rng, h=80, w=104):
    """A bool candidate image: two or three straight lines 1-2 px wide (an L or a T
    among them) and a few specks."""
    yy, xx = np.mgrid[:h, :w] + 0.5
    img = np.zeros((h, w), bool)
    for _ in range(rng.integers(2, 4)):
        a = rng.uniform(0, np.pi)
        c = rng.uniform([10, 10], [w - 10, h - 10])
        dist = np.abs((xx - c[0]) * np.sin(a) - (yy - c[1]) * np.cos(a))
        along = (xx - c[0]) * np.cos(a) + (yy - c[1]) * np.sin(a)
        img |= (dist <= rng.uniform(0.5, 1.0)) & (np.abs(along) <= rng.uniform(15, 45))
    img |= rng.random((h, w)) < 0.004
    return img


@pytest.mark.parametrize("grow_iters", [10, 2])  # 2: the round cap ends most lines
def test_line_growth_equals_seed_by_seed_reference(grow_iters):
    p = lines.LineParams(grow_iters=grow_iters)
    rng = np.random.default_rng(3)
    images = np.stack([_line_image(rng) for _ in range(6)])
    ends, counts = jax.jit(jax.vmap(lambda c: lines._grow_lines(c, p)))(jnp.asarray(images))
    grown = 0
    for img, e, n in zip(images, np.asarray(ends), np.asarray(counts), strict=True):
        ref_e, ref_n = _reference_growth(img, p)
        np.testing.assert_array_equal(n, ref_n)
        np.testing.assert_allclose(e, ref_e, atol=2e-3)
        grown += int((ref_n >= p.min_pixels).sum())
    assert grown >= 12  # the images hold lines to grow, not only specks
