"""Blob formation (seed 4.4.1): connected components of the classified image and their
statistics, with fixed capacity per class.

Connectivity: 4-connected by default (a pixel joins its left, right, upper and lower
neighbours of the same class; ``scipy.ndimage.label``'s default), or 8-connected.

Labelling works on horizontal runs (maximal same-class row segments), then merges runs
of neighbouring rows by parent pointers, like a parallel union-find (Shiloach-Vishkin
hooking): every pixel starts pointing at the first pixel of its run. Each round, for
every link between two rows, the root with the larger index is hooked onto the smaller
root (a scatter-min), then pointers jump until every pixel points at a root. A convex
blob is done in one round; each further round is needed only where a component's runs
meet from two sides (a U, a spiral). It stops when every link joins pixels with the same
root, or after ``max_iters`` rounds (``converged`` says which). A component's label is
the flat index (row * W + column) of its first pixel in raster order: pointers only ever
decrease and stay within the component, so the fixed point is the component's minimum.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.field import ColorClass

# Classes whose blobs are formed: those of objects (white and green go to line detection).
BLOB_CLASSES = (
    ColorClass.ORANGE,
    ColorClass.YELLOW,
    ColorClass.SKY_BLUE,
    ColorClass.PINK,
    ColorClass.RED,
    ColorClass.DARK_BLUE,
)


def _shift(a: jnp.ndarray, dv: int, du: int, fill) -> jnp.ndarray:
    """out[v, u] = a[v + dv, u + du], ``fill`` outside the image."""
    h, w = a.shape
    padded = jnp.pad(a, ((1, 1), (1, 1)), constant_values=fill)
    return padded[1 + dv : 1 + dv + h, 1 + du : 1 + du + w]


def _compress(parent: jnp.ndarray, flat_parent: jnp.ndarray) -> jnp.ndarray:
    """Jump (H, W) pointers into the (H * W + 1,) table ``flat_parent`` until each names
    a root (a pixel pointing at itself; H * W is the outside-the-mask sentinel)."""

    def cond(state):
        return jnp.any(state[0] != state[1])

    def body(state):
        p, _ = state
        return flat_parent[p], p

    return jax.lax.while_loop(cond, body, (flat_parent[parent], parent))[0]


def _row_cummax(a: jnp.ndarray) -> jnp.ndarray:
    """Running maximum along each row of a (H, W) array, by log2(W) shifted maxima:
    dense slices, several times faster on CPU than ``lax.cummax``'s scan lowering."""
    w = a.shape[1]
    d = 1
    while d < w:
        a = jnp.maximum(a, jnp.pad(a, ((0, 0), (d, 0)), constant_values=0)[:, :w])
        d *= 2
    return a


def label_components(
    classes: jnp.ndarray, mask: jnp.ndarray, connectivity: int = 4, max_iters: int = 256
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """Connected components of same-class pixels within ``mask``.

    Args:
      classes: (H, W) integer class image.
      mask: (H, W) bool, pixels to label.
      connectivity: 4 or 8 (static).
      max_iters: most hooking rounds (static).
    Returns:
      labels (H, W) int32 (H * W outside the mask), converged () bool, rounds () int32.
    """
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")
    h, w = classes.shape
    n = h * w

    def link(dv, du):
        return mask & _shift(mask, dv, du, False) & (classes == _shift(classes, dv, du, -1))

    left = link(0, -1)
    # The latest run start at or left of a pixel (columns are >= 0) is its run's start.
    cols = jnp.broadcast_to(jnp.arange(w, dtype=jnp.int32), (h, w))
    rows = jnp.arange(h, dtype=jnp.int32)[:, None] * w
    start = _row_cummax(jnp.where(left, 0, cols))
    init = jnp.where(mask, rows + start, n)
    up = link(-1, 0)
    # Of the vertical links between the same two runs only the leftmost is needed: the
    # rest hook the same roots and would only collide in the scatter.
    up &= ~(_shift(up, 0, -1, False) & left & _shift(left, -1, 0, False))
    links = [((-1, 0), up)]
    if connectivity == 8:
        links += [((-1, -1), link(-1, -1)), ((-1, 1), link(-1, 1))]

    def consistent(lab):
        return ~jnp.any(jnp.stack([s & (lab != _shift(lab, dv, du, n)) for (dv, du), s in links]))

    def step(state):
        lab, _, it = state
        flat = jnp.concatenate([lab.reshape(-1), jnp.array([n], jnp.int32)])
        for (dv, du), s in links:
            other = _shift(lab, dv, du, n)
            # Index n + 1 lies past the table: pixels without this link update nothing.
            hi = jnp.where(s, jnp.maximum(lab, other), n + 1)
            flat = flat.at[hi.reshape(-1)].min(jnp.minimum(lab, other).reshape(-1), mode="drop")
        lab = _compress(lab, flat)
        return lab, consistent(lab), it + 1

    def cond(state):
        return ~state[1] & (state[2] < max_iters)

    state = (init, consistent(init), jnp.int32(0))
    lab, converged, rounds = jax.lax.while_loop(cond, step, state)
    return lab, converged, rounds


@struct.dataclass
class Blobs:
    """Blob statistics, (C, K) slots for the C classes of ``BLOB_CLASSES``, largest first.

    area: int32 pixels; bbox: (C, K, 4) int32 (u_min, v_min, u_max, v_max), inclusive
    columns/rows; centroid: (C, K, 2) float32 image coordinates (pixel centres);
    density: float32 area / bbox area; bottom_left, bottom_right: (C, K, 2) int32
    (u, v) of the lowest pixel (leftmost, rightmost among the lowest); label: int32
    component label; valid: bool, a real blob passing the size and density filters.
    """

    area: jnp.ndarray
    bbox: jnp.ndarray
    centroid: jnp.ndarray
    density: jnp.ndarray
    bottom_left: jnp.ndarray
    bottom_right: jnp.ndarray
    label: jnp.ndarray
    valid: jnp.ndarray


def top_k_small(score: jnp.ndarray, k: int) -> tuple[jnp.ndarray, jnp.ndarray]:
    """``lax.top_k`` of a 1-D non-negative ``score`` for small k, by k argmax passes.

    Same order as ``lax.top_k`` (descending, ties by lower index); O(k n) instead of the
    sort XLA's CPU top_k does, which costs milliseconds on an image.
    """

    def take(s, _):
        i = jnp.argmax(s)
        return s.at[i].set(-1), (s[i], i)

    _, (vals, idx) = jax.lax.scan(take, score, None, length=k)
    return vals, idx.astype(jnp.int32)


def blob_statistics(
    classes: jnp.ndarray,
    labels: jnp.ndarray,
    capacity: int = 8,
    min_area: int = 4,
    min_density: float = 0.2,
    blob_classes=BLOB_CLASSES,
    max_blobs: int = 1024,
) -> Blobs:
    """Statistics of the ``capacity`` largest blobs of each class (see ``Blobs``).

    Components are first given slots in raster order of their first pixel; the
    statistics are segment reductions over those ``max_blobs`` slots (components past
    the first ``max_blobs`` of a frame, all noise in practice, are left out).
    """
    h, w = classes.shape
    n = h * w
    lab = labels.reshape(-1)
    flat = jnp.arange(n, dtype=jnp.int32)
    v, u = jnp.divmod(flat, w)
    is_root = lab == flat
    rank = jnp.cumsum(is_root, dtype=jnp.int32) - 1
    slot = jnp.where(lab < n, rank[jnp.minimum(lab, n - 1)], max_blobs)
    slot = jnp.minimum(slot, max_blobs)
    seg = dict(segment_ids=slot, num_segments=max_blobs + 1)
    sums = jax.ops.segment_sum(jnp.stack([jnp.ones_like(u), u, v], -1), **seg)[:max_blobs]
    key = jnp.stack([-u, -v, u, v, v * w + u, v * w + (w - 1 - u)], -1)
    maxes = jax.ops.segment_max(key, **seg)[:max_blobs]
    area = sums[:, 0]
    u0, v0, u1, v1, low_right, low_left = (maxes[:, i] for i in range(6))
    u0, v0 = -u0, -v0
    # Slot s's root is where the non-decreasing rank first reaches s: a binary search
    # per slot instead of ``jnp.nonzero``'s second scan and scatter over the image.
    root = jnp.searchsorted(rank, jnp.arange(max_blobs, dtype=jnp.int32)).astype(jnp.int32)
    root = jnp.where(root < n, root, 0)
    root_class = classes.reshape(-1)[root]

    def per_class(c):
        score = jnp.where((root_class == c) & (area > 0), area, 0)
        top_area, idx = top_k_small(score, capacity)
        a = top_area.astype(jnp.float32)
        box = jnp.stack([u0[idx], v0[idx], u1[idx], v1[idx]], axis=-1)
        box_area = ((box[:, 2] - box[:, 0] + 1) * (box[:, 3] - box[:, 1] + 1)).astype(jnp.float32)
        density = jnp.where(top_area > 0, a / jnp.maximum(box_area, 1.0), 0.0)
        centroid = sums[idx, 1:].astype(jnp.float32) / jnp.maximum(a, 1.0)[:, None] + 0.5
        lr, ll = low_right[idx], low_left[idx]
        return Blobs(
            area=top_area,
            bbox=box,
            centroid=centroid,
            density=density,
            bottom_left=jnp.stack([w - 1 - ll % w, ll // w], -1),
            bottom_right=jnp.stack([lr % w, lr // w], -1),
            label=root[idx],
            valid=(top_area >= min_area) & (density >= min_density),
        )

    return jax.vmap(per_class)(jnp.asarray([int(c) for c in blob_classes], jnp.int32))


def form_blobs(
    classes: jnp.ndarray,
    capacity: int = 8,
    min_area: int = 4,
    min_density: float = 0.2,
    max_iters: int = 256,
) -> tuple[Blobs, jnp.ndarray, jnp.ndarray]:
    """Label the object-class pixels of a (H, W) class image and collect blob statistics.

    Returns (blobs, labels (H, W) int32, converged () bool).
    """
    mask = jnp.isin(classes, jnp.asarray([int(c) for c in BLOB_CLASSES]))
    labels, converged, _ = label_components(classes, mask, 4, max_iters)
    return blob_statistics(classes, labels, capacity, min_area, min_density), labels, converged
