"""Blob formation (report section 4.4.1): connected components of the classified image and their
statistics, with fixed capacity per class.

Connectivity: 4-connected by default (a pixel joins its left, right, upper and lower
neighbours of the same class; ``scipy.ndimage.label``'s default), or 8-connected.

Labelling works on horizontal runs (maximal same-class row segments) compacted into a
list of at most ``max_runs`` runs in raster order, and on the links between runs of
neighbouring rows compacted into a list of at most ``max_links`` (only the leftmost
vertical link between the same two runs is kept). Compaction is a cumulative sum over
the image and a binary search per list entry, so the merging rounds touch a few hundred
runs and links per frame, not every pixel. Runs are merged like a parallel union-find
(Shiloach-Vishkin hooking): every run starts as its own root; each round, for every
link, the root with the larger index is hooked onto the smaller root (a scatter-min),
then pointers jump until every run points at a root. A convex blob is done in one round;
each further round is needed only where a component's runs meet from two sides (a U, a
spiral). It stops when every link joins runs with the same root, or after ``max_iters``
rounds. Roots only ever decrease and stay within the component, so a component's root is
its first run in raster order, and its label is the flat index (row * W + column) of
that run's first pixel: the component's first pixel in raster order.

Overflow (static capacities): runs past the first ``max_runs`` of a frame are left
unlabelled (label H * W, as outside the mask) and their links dropped; links past the
first ``max_links`` are dropped, which can split a component. Either way ``converged``
is false. Both capacities are capped at what the image can hold, so small images never
overflow. 64 rendered 160 x 208 frames have at most 160 runs (mean 38); noise has thousands.

Blob statistics are segment reductions over the runs (a run contributes its length,
column sum, extent and lowest pixels in closed form), not over the pixels.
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


def _shift(a: jax.Array, dv: int, du: int, fill) -> jax.Array:
    """out[v, u] = a[v + dv, u + du], ``fill`` outside the image."""
    h, w = a.shape
    padded = jnp.pad(a, ((1, 1), (1, 1)), constant_values=fill)
    return padded[1 + dv : 1 + dv + h, 1 + du : 1 + du + w]


def _row_cummax(a: jax.Array) -> jax.Array:
    """Running maximum along each row of a (H, W) array, by log2(W) shifted maxima:
    dense slices, several times faster on CPU than ``lax.cummax``'s scan lowering."""
    w = a.shape[1]
    d = 1
    while d < w:
        a = jnp.maximum(a, jnp.pad(a, ((0, 0), (d, 0)), constant_values=0)[:, :w])
        d *= 2
    return a


def _flat_cumsum(marker: jax.Array) -> jax.Array:
    """Inclusive cumulative count of a bool array in raster order, flattened."""
    return jnp.cumsum(marker.reshape(-1), dtype=jnp.int32)


def _compact(cs: jax.Array, capacity: int) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Flat indices of the first ``capacity`` true entries of a marker, given its
    inclusive cumulative count ``cs`` (``_flat_cumsum``).

    Returns (index (capacity,) int32, 0 past the count; valid (capacity,) bool; count ()
    int32, the number of true entries, which may exceed ``capacity``). A binary search
    per entry on the cumulative count: cheaper on CPU than a scatter over the image.
    """
    k = jnp.arange(capacity, dtype=jnp.int32)
    idx = jnp.searchsorted(cs, k + 1, side="left").astype(jnp.int32)
    valid = k < cs[-1]
    return jnp.where(valid, idx, 0), valid, cs[-1]


@struct.dataclass
class Runs:
    """Horizontal runs of a frame in raster order, ``max_runs`` slots.

    start: flat index of the first pixel; end_u: last column (inclusive); root: index of
    the component's first run (its own index for a root); valid: a real run; cls: class;
    run_id: (H, W) int32 index of each pixel's run (garbage outside the mask).
    """

    start: jax.Array
    end_u: jax.Array
    root: jax.Array
    valid: jax.Array
    run_id: jax.Array


def label_runs(
    classes: jax.Array,
    mask: jax.Array,
    connectivity: int = 4,
    max_iters: int = 256,
    max_runs: int = 1024,
    max_links: int = 1024,
) -> tuple[Runs, jax.Array, jax.Array]:
    """Components of same-class pixels within ``mask``, as merged runs (see module doc).

    Returns (runs, converged () bool, rounds () int32).
    """
    if connectivity not in (4, 8):
        raise ValueError(f"connectivity must be 4 or 8, got {connectivity}")
    h, w = classes.shape
    n = h * w
    max_runs = min(max_runs, n)

    def link(dv, du):
        return mask & _shift(mask, dv, du, False) & (classes == _shift(classes, dv, du, -1))

    left = link(0, -1)
    right = _shift(left, 0, 1, False)
    cols = jnp.broadcast_to(jnp.arange(w, dtype=jnp.int32), (h, w))
    # The last column of a pixel's run: the earliest run end at or right of it.
    end_u = w - 1 - _row_cummax(jnp.where(right, 0, w - 1 - cols)[:, ::-1])[:, ::-1]
    is_start = mask & ~left
    cs_start = _flat_cumsum(is_start)
    start, valid, n_runs = _compact(cs_start, max_runs)
    run_id = (cs_start - 1).reshape(h, w)
    run_end = end_u.reshape(-1)[start]

    up = link(-1, 0)
    # Of the vertical links between the same two runs only the leftmost is needed: the
    # rest hook the same roots.
    up &= ~(_shift(up, 0, -1, False) & left & _shift(left, -1, 0, False))
    dirs = [(-1, 0)]
    markers = [up]
    if connectivity == 8:
        dirs += [(-1, -1), (-1, 1)]
        markers += [link(-1, -1), link(-1, 1)]
    n_dirs = len(dirs)
    max_links = min(max_links, n_dirs * n)
    pos, lvalid, n_links = _compact(_flat_cumsum(jnp.concatenate(markers)), max_links)
    offset = jnp.asarray([dv * w + du for dv, du in dirs], jnp.int32)
    p = pos % n
    q = jnp.clip(p + offset[pos // n], 0, n - 1)
    rid = run_id.reshape(-1)
    a, b = rid[p], rid[q]
    # Links touching runs past the capacity are dropped (index max_runs: the sentinel).
    lvalid &= (a < max_runs) & (b < max_runs)
    a = jnp.where(lvalid, a, max_runs)
    b = jnp.where(lvalid, b, max_runs)
    overflow = (n_runs > max_runs) | (n_links > max_links)

    parent, converged, rounds = union_find(a, b, lvalid, max_runs + 1, max_iters)
    runs = Runs(start=start, end_u=run_end, root=parent[:max_runs], valid=valid, run_id=run_id)
    return runs, converged & ~overflow, rounds


def union_find(a: jax.Array, b: jax.Array, valid: jax.Array, size: int, max_iters: int
               ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Components of the graph on nodes ``0 .. size-1`` with edges (a[i], b[i]) (L,)
    int32 where ``valid`` (L,) bool, by Shiloach-Vishkin hooking (module doc): every
    node's root, the smallest node of its component, after at most ``max_iters``
    (static) rounds. Index ``size - 1`` may serve invalid edges as a sentinel.

    Returns (root (size,) int32, converged () bool, rounds () int32).
    """
    def compress(parent):
        def body(state):
            par, _ = state
            nxt = par[par]
            return nxt, jnp.any(nxt != par)

        return jax.lax.while_loop(lambda s: s[1], body, (parent, jnp.array(True)))[0]

    def consistent(parent):
        return ~jnp.any(valid & (parent[a] != parent[b]))

    def step(state):
        parent, _, it = state
        ra, rb = parent[a], parent[b]
        hi = jnp.where(valid, jnp.maximum(ra, rb), size)
        parent = parent.at[hi].min(jnp.minimum(ra, rb), mode="drop")
        parent = compress(parent)
        return parent, consistent(parent), it + 1

    def cond(state):
        return ~state[1] & (state[2] < max_iters)

    init = jnp.arange(size, dtype=jnp.int32)
    return jax.lax.while_loop(cond, step, (init, consistent(init), jnp.int32(0)))


def run_labels(runs: Runs, mask: jax.Array) -> jax.Array:
    """(H, W) int32 pixel labels of labelled runs: H * W outside the mask or past the run
    capacity, else the flat index of the component's first pixel."""
    h, w = mask.shape
    n = h * w
    max_runs = runs.start.shape[0]
    table = jnp.concatenate([runs.start[runs.root], jnp.array([n], jnp.int32)])
    rid = jnp.where(mask & (runs.run_id < max_runs), runs.run_id, max_runs)
    return table[rid]


def label_components(
    classes: jax.Array,
    mask: jax.Array,
    connectivity: int = 4,
    max_iters: int = 256,
    max_runs: int = 1024,
    max_links: int = 1024,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Connected components of same-class pixels within ``mask``.

    Args:
      classes: (H, W) integer class image.
      mask: (H, W) bool, pixels to label.
      connectivity: 4 or 8 (static).
      max_iters: most hooking rounds (static).
      max_runs, max_links: static capacities (see the module doc for overflow).
    Returns:
      labels (H, W) int32 (H * W outside the mask), converged () bool, rounds () int32.
    """
    runs, converged, rounds = label_runs(
        classes, mask, connectivity, max_iters, max_runs, max_links
    )
    return run_labels(runs, mask), converged, rounds


@struct.dataclass
class Blobs:
    """Blob statistics, (C, K) slots for the C classes of ``BLOB_CLASSES``, largest first.

    area: int32 pixels; bbox: (C, K, 4) int32 (u_min, v_min, u_max, v_max), inclusive
    columns/rows; centroid: (C, K, 2) float32 image coordinates (pixel centres);
    density: float32 area / bbox area; bottom_left, bottom_right: (C, K, 2) int32
    (u, v) of the lowest pixel (leftmost, rightmost among the lowest); label: int32
    component label; valid: bool, a real blob passing the size and density filters.
    """

    area: jax.Array
    bbox: jax.Array
    centroid: jax.Array
    density: jax.Array
    bottom_left: jax.Array
    bottom_right: jax.Array
    label: jax.Array
    valid: jax.Array


def top_k_small(score: jax.Array, k: int) -> tuple[jax.Array, jax.Array]:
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
    classes: jax.Array,
    runs: Runs,
    capacity: int = 8,
    min_area: int = 4,
    min_density: float = 0.2,
    blob_classes=BLOB_CLASSES,
    max_blobs: int = 256,
) -> Blobs:
    """Statistics of the ``capacity`` largest blobs of each class (see ``Blobs``).

    Components are first given slots in raster order of their first run; the statistics
    are segment reductions of per-run terms over those ``max_blobs`` slots (components
    past the first ``max_blobs`` of a frame, all noise in practice, are left out).
    """
    h, w = classes.shape
    max_runs = runs.start.shape[0]
    max_blobs = min(max_blobs, max_runs)
    r = jnp.arange(max_runs, dtype=jnp.int32)
    is_root = runs.valid & (runs.root == r)
    rank = jnp.cumsum(is_root, dtype=jnp.int32) - 1
    slot = jnp.where(runs.valid, rank[runs.root], max_blobs)
    slot = jnp.minimum(slot, max_blobs)
    v, u = jnp.divmod(runs.start, w)
    e = runs.end_u
    length = e - u + 1
    seg = dict(segment_ids=slot, num_segments=max_blobs + 1)
    # Column sum of a run: length * (first + last) / 2, an integer.
    terms = jnp.stack([length, length * (u + e) // 2, length * v], -1)
    sums = jax.ops.segment_sum(terms, **seg)[:max_blobs]
    key = jnp.stack([-u, -v, e, v, v * w + e, v * w + (w - 1 - u)], -1)
    maxes = jax.ops.segment_max(key, **seg)[:max_blobs]
    area = sums[:, 0]
    u0, v0, u1, v1, low_right, low_left = (maxes[:, i] for i in range(6))
    u0, v0 = -u0, -v0
    # Slot s's root run is where the non-decreasing rank first reaches s.
    root_run = jnp.searchsorted(rank, jnp.arange(max_blobs, dtype=jnp.int32)).astype(jnp.int32)
    root = runs.start[jnp.minimum(root_run, max_runs - 1)]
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
    classes: jax.Array,
    capacity: int = 8,
    min_area: int = 4,
    min_density: float = 0.2,
    max_iters: int = 256,
    max_runs: int = 1024,
    max_links: int = 1024,
) -> tuple[Blobs, jax.Array, jax.Array]:
    """Label the object-class pixels of a (H, W) class image and collect blob statistics.

    Returns (blobs, labels (H, W) int32, converged () bool).
    """
    mask = jnp.isin(classes, jnp.asarray([int(c) for c in BLOB_CLASSES]))
    runs, converged, _ = label_runs(classes, mask, 4, max_iters, max_runs, max_links)
    b = blob_statistics(classes, runs, capacity, min_area, min_density)
    return b, run_labels(runs, mask), converged
