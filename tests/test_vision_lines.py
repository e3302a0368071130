"""Line-detection building blocks against independent references: the candidate
components against scipy.ndimage.label (8-connected), the half-size reduction against a
NumPy count."""

import jax
import jax.numpy as jnp
import numpy as np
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


def test_reduce_half_takes_dominant_class_with_line_priority():
    rng = np.random.default_rng(1)
    classes = rng.integers(0, 9, (16, 20))
    ours = np.asarray(lines.reduce_half(jnp.asarray(classes)))
    blocks = classes.reshape(8, 2, 10, 2).transpose(0, 2, 1, 3).reshape(8, 10, 4)
    counts = np.stack([(blocks == c).sum(-1) for c in range(9)], -1)
    priority = np.array([2, 3, 1, 1, 1, 1, 1, 1, 0])  # white, then green, unknown last
    np.testing.assert_array_equal(ours, np.argmax(counts * 4 + priority, -1))
