"""Field line detection (report section 4.4.4), jittable with fixed capacities.

1. ``reduce_half``: each 2x2 square becomes one pixel of its dominant class; ties go to
   white, then green (so thin lines survive the reduction), then the other classes.
2. Line candidates: white pixels with a green pixel within ``reach`` pixels in at
   least 6 of the 8 directions (so the horizon, a white wall over green, is no line).
3. Seeds: the first candidate of each run along 6 columns (20 pixels apart) and 5 rows
   (19 apart) of the half-size image.
4. Growth, seed by seed (pixels taken by one line are not taken again, and a seed
   already taken grows nothing; ``_grow_lines``), over the list of candidate pixels (the
   first ``max_candidates`` in raster order; a frame has a few hundred at most):
   the region starts as the candidates within ``seed_radius`` of the report, then for
   up to ``grow_iters`` rounds (fewer once it stops changing) takes the candidates of
   the report's 8-connected candidate component that lie near the region's running
   least-squares line (perpendicular distance <= ``tol`` + 1.5 x the region's RMS
   residual) and within ``step`` pixels beyond its current ends along the line. This
   is the report's breadth-first search with a bounded number of rounds of ``step``
   pixels each: it follows the line and stops at a break point where another line
   leaves it at an angle.
5. Lines with at least ``min_pixels`` pixels are kept; near-collinear lines (angle <
   ``merge_angle``, each centre within ``merge_offset`` pixels of the other's line) are
   merged into the first of them.
6. End points go to the floor by the camera model; pairs of lines meeting at more than
   45 degrees give a corner: L where the crossing is near an end of both, T where it is
   near an end of one and inside the other.

Image coordinates of the outputs are full-size (x right, y down, pixels; see camera).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from aibojax.field import ColorClass
from aibojax.types import LinePercepts
from aibojax.vision import blobs, camera

WHITE, GREEN = int(ColorClass.WHITE), int(ColorClass.GREEN)
SCAN_COLUMNS = tuple(2 + 20 * i for i in range(6))
SCAN_ROWS = tuple(2 + 19 * i for i in range(5))
DIRECTIONS = ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1))


@struct.dataclass
class LineParams:
    """Tuning of line detection (pixels of the half-size image unless stated)."""

    reach: int = struct.field(pytree_node=False, default=6)
    num_seeds: int = struct.field(pytree_node=False, default=24)
    max_candidates: int = struct.field(pytree_node=False, default=1024)
    grow_iters: int = struct.field(pytree_node=False, default=10)
    seed_radius: float = 3.0
    step: float = 10.0
    tol: float = 1.5
    min_pixels: int = 12
    merge_angle: float = 0.0873  # radians (5 degrees)
    merge_offset: float = 3.0
    corner_end: float = 0.2  # metres: crossing this near an end point counts as at the end


DEFAULT_LINE_PARAMS = LineParams()




def reduce_half(classes: jax.Array) -> jax.Array:
    """(H, W) class image -> (H/2, W/2) int32 of the dominant class of each 2x2 square."""
    h, w = classes.shape
    blocks = classes.reshape(h // 2, 2, w // 2, 2).transpose(0, 2, 1, 3).reshape(h // 2, w // 2, 4)
    priority = [1] * 9
    priority[WHITE], priority[GREEN], priority[8] = 3, 2, 0
    # Running best over the classes keeps one (h/2, w/2) score, not a one-hot per pixel.
    best_score, best = (
        jnp.full(blocks.shape[:2], -1, jnp.int32),
        jnp.zeros(blocks.shape[:2], jnp.int32),
    )
    for c in range(9):
        score = (blocks == c).sum(-1, dtype=jnp.int32) * 4 + priority[c]
        better = score > best_score  # strict: ties go to the lower class id, like argmax
        best_score, best = jnp.where(better, score, best_score), jnp.where(better, c, best)
    return best


def line_candidates(small: jax.Array, reach: int = 6) -> jax.Array:
    """(h, w) bool: white pixels with green within ``reach`` in >= 6 of 8 directions."""
    h, w = small.shape
    green = jnp.pad(small == GREEN, reach, constant_values=False)
    steps = jnp.asarray(DIRECTIONS, jnp.int32)

    def look(k, seen):
        def one(step):
            start = (reach + k * step[0], reach + k * step[1])
            return jax.lax.dynamic_slice(green, start, (h, w))

        return seen | jax.vmap(one)(steps)

    seen = jax.lax.fori_loop(1, reach + 1, look, jnp.zeros((len(DIRECTIONS), h, w), bool))
    return (small == WHITE) & (seen.sum(0) >= 6)


def _seeds(cand: jax.Array, num_seeds: int) -> jax.Array:
    """(num_seeds,) flat indices of run starts on the scan lines, -1 where none."""
    starts = jnp.zeros(cand.shape, bool)
    cols = jnp.asarray(SCAN_COLUMNS)
    rows = jnp.asarray(SCAN_ROWS)
    col_c = cand[:, cols]
    col_start = col_c & ~jnp.pad(col_c, ((1, 0), (0, 0)))[:-1]
    starts = starts.at[:, cols].set(col_start)
    row_c = cand[rows, :]
    row_start = row_c & ~jnp.pad(row_c, ((0, 0), (1, 0)))[:, :-1]
    starts = starts.at[rows, :].max(row_start)
    return jnp.nonzero(starts.reshape(-1), size=num_seeds, fill_value=-1)[0]


def _fit(mask, xy):
    """Least-squares line of the points (N, 2) in mask (N,): centre (2,), unit direction
    (2,), count."""
    m = mask.astype(jnp.float32)
    n = m.sum()
    c = (xy * m[:, None]).sum(0) / jnp.maximum(n, 1.0)
    d = (xy - c) * m[:, None]
    sxx, syy, sxy = (d[..., 0] ** 2).sum(), (d[..., 1] ** 2).sum(), (d[..., 0] * d[..., 1]).sum()
    angle = 0.5 * jnp.arctan2(2 * sxy, sxx - syy)
    return c, jnp.stack([jnp.cos(angle), jnp.sin(angle)]), n


def _along(rel, e):
    """Projection of the points ``rel`` (N, 2) on the unit direction ``e`` (2,), written out
    rather than a matrix product (which a GPU runs at TF32 precision by default)."""
    return rel[..., 0] * e[0] + rel[..., 1] * e[1]


def _grow_round(region, member, near_seed, xy, params: LineParams):
    """One growth round (see module doc): the new region, from the current one."""
    c, e, n = _fit(region, xy)
    rel = xy - c
    along = _along(rel, e)
    perp = jnp.abs(rel[..., 0] * e[1] - rel[..., 1] * e[0])
    rms = jnp.sqrt(jnp.where(region, perp**2, 0.0).sum() / jnp.maximum(n, 1.0))
    lo = jnp.where(region, along, jnp.inf).min() - params.step
    hi = jnp.where(region, along, -jnp.inf).max() + params.step
    take = member & (perp <= params.tol + 1.5 * rms) & (along >= lo) & (along <= hi)
    return jnp.where(n >= 3, take | near_seed, region)


@struct.dataclass
class _Growth:
    """The state of ``_grow_lines``: candidates taken (C,) by finished lines; the line
    growing now (``growing``): its region, component members and seed disc (C,) bool,
    its seed slot and rounds so far; ``next``, the first seed slot not yet visited; the
    outputs per seed slot, ends (S, 2, 2) and pixel counts (S,)."""

    taken: jax.Array
    region: jax.Array
    member: jax.Array
    near_seed: jax.Array
    growing: jax.Array
    slot: jax.Array
    rounds: jax.Array
    next: jax.Array
    ends: jax.Array
    count: jax.Array


def _grow_lines(cand: jax.Array, params: LineParams) -> tuple[jax.Array, jax.Array]:
    """Lines grown from the seeds of the (h, w) bool candidate image (module doc, steps
    3-4): (ends (S, 2, 2) half-size pixels, pixel counts (S,) int32) per seed slot, zero
    for a seed that grows nothing.

    Seed by seed, a seed whose candidate an earlier line took is skipped, and each line
    grows until a round changes nothing or for ``grow_iters`` rounds. One loop runs both
    levels, a growth round a trip, the next seed taken up in the trip after a line ends:
    batched, the trips are the most any one frame needs, where a seed loop around a
    growth loop would run, for every seed, the rounds of that seed's slowest frame."""
    # Growth works on the list of candidate pixels (raster order), not the whole image.
    h, w = cand.shape
    n = h * w
    idx = jnp.nonzero(cand.reshape(-1), size=params.max_candidates, fill_value=n)[0]
    present = idx < n
    safe = jnp.minimum(idx, n - 1)
    pts = jnp.stack([safe % w + 0.5, safe // w + 0.5], -1).astype(jnp.float32)
    comp = jnp.where(present, _candidate_components(idx, h, w), -1)
    seeds = _seeds(cand, params.num_seeds)
    at = jnp.minimum(jnp.searchsorted(idx, seeds), params.max_candidates - 1)
    s = seeds.shape[0]
    slots = jnp.arange(s)
    seed_ok = (seeds >= 0) & (idx[at] == seeds)

    def pending(g):
        return seed_ok & ~g.taken[at] & (slots >= g.next)

    def trip(g):
        waiting = pending(g)
        begin = ~g.growing & waiting.any()
        j = jnp.argmax(waiting)
        k = at[j]
        member = (comp == comp[k]) & present & ~g.taken
        near = member & (jnp.linalg.norm(pts - pts[k], axis=-1) <= params.seed_radius)
        region = jnp.where(begin, near, g.region)
        member = jnp.where(begin, member, g.member)
        near = jnp.where(begin, near, g.near_seed)
        growing = g.growing | begin
        slot = jnp.where(begin, j, g.slot)
        rounds = jnp.where(begin, 0, g.rounds) + 1
        new = _grow_round(region, member, near, pts, params)
        done = growing & (jnp.all(new == region) | (rounds >= params.grow_iters))
        ends, count = _segment(new, pts)
        return _Growth(
            taken=jnp.where(done, g.taken | new, g.taken), region=new, member=member,
            near_seed=near, growing=growing & ~done, slot=slot, rounds=rounds,
            next=jnp.where(begin, j + 1, g.next),
            ends=g.ends.at[slot].set(jnp.where(done, ends, g.ends[slot])),
            count=g.count.at[slot].set(jnp.where(done, count.astype(jnp.int32),
                                                 g.count[slot])))

    c = idx.shape[0]
    no = jnp.zeros(c, bool)
    start = _Growth(taken=no, region=no, member=no, near_seed=no, growing=jnp.array(False),
                    slot=jnp.int32(0), rounds=jnp.int32(0), next=jnp.int32(0),
                    ends=jnp.zeros((s, 2, 2), jnp.float32), count=jnp.zeros(s, jnp.int32))
    g = jax.lax.while_loop(lambda g: g.growing | pending(g).any(), trip, start)
    return g.ends, g.count


def _segment(region, xy):
    c, e, n = _fit(region, xy)
    along = _along(xy - c, e)
    lo = jnp.where(region, along, jnp.inf).min()
    hi = jnp.where(region, along, -jnp.inf).max()
    ends = jnp.stack([c + lo * e, c + hi * e])
    return jnp.where(n > 0, ends, 0.0), n


def _merge(ends, valid, params: LineParams):
    """Merge near-collinear segments (S, 2, 2) into the first of each group."""
    d = ends[:, 1] - ends[:, 0]
    angle = jnp.arctan2(d[:, 1], d[:, 0])
    centre = ends.mean(1)
    normal = jnp.stack([-jnp.sin(angle), jnp.cos(angle)], -1)
    diff = jnp.abs((angle[:, None] - angle[None] + jnp.pi / 2) % jnp.pi - jnp.pi / 2)
    off_ij = jnp.abs(((centre[None] - centre[:, None]) * normal[:, None]).sum(-1))
    similar = (diff < params.merge_angle) & (off_ij < params.merge_offset)
    similar = similar & (off_ij.T < params.merge_offset) & valid[:, None] & valid[None]
    s = valid.shape[0]
    earlier = jnp.arange(s)[:, None] < jnp.arange(s)[None]
    parent = jnp.where(
        (similar & earlier).any(0), jnp.argmax(similar & earlier, axis=0), jnp.arange(s)
    )
    # Merged extent: all member end points projected on the parent's line.
    pts = ends.reshape(-1, 2)
    owner = jnp.repeat(parent, 2)
    e = d / jnp.maximum(jnp.linalg.norm(d, axis=-1, keepdims=True), 1e-9)
    t = ((pts - ends[owner, 0]) * e[owner]).sum(-1)
    tv = jnp.where(jnp.repeat(valid, 2), t, jnp.nan)
    lo = jax.ops.segment_min(jnp.nan_to_num(tv, nan=jnp.inf), owner, num_segments=s)
    hi = jax.ops.segment_max(jnp.nan_to_num(tv, nan=-jnp.inf), owner, num_segments=s)
    merged = jnp.stack([ends[:, 0] + lo[:, None] * e, ends[:, 0] + hi[:, None] * e], axis=1)
    keep = valid & (parent == jnp.arange(s))
    return jnp.where(keep[:, None, None], merged, 0.0), keep


def _corners(ground, ok, params: LineParams):
    """Corner type of every pair of floor segments (S, 2, 2)."""
    s = ok.shape[0]
    i, j = jnp.triu_indices(s, 1)
    a0, a1, b0, b1 = ground[i, 0], ground[i, 1], ground[j, 0], ground[j, 1]
    da, db = a1 - a0, b1 - b0
    cross = da[:, 0] * db[:, 1] - da[:, 1] * db[:, 0]
    la, lb = jnp.linalg.norm(da, axis=-1), jnp.linalg.norm(db, axis=-1)
    sin = jnp.abs(cross) / jnp.maximum(la * lb, 1e-9)
    safe = jnp.where(jnp.abs(cross) > 1e-9, cross, 1e-9)
    w = b0 - a0
    ta = (w[:, 0] * db[:, 1] - w[:, 1] * db[:, 0]) / safe  # along a, fraction of its length
    tb = (w[:, 0] * da[:, 1] - w[:, 1] * da[:, 0]) / safe
    p = a0 + ta[:, None] * da
    # Metres from the crossing to the nearest end (negative: inside the segment).
    end_a = jnp.minimum(jnp.abs(ta), jnp.abs(ta - 1)) * la
    end_b = jnp.minimum(jnp.abs(tb), jnp.abs(tb - 1)) * lb
    inside_a = (ta > 0) & (ta < 1) & (end_a > params.corner_end)
    inside_b = (tb > 0) & (tb < 1) & (end_b > params.corner_end)
    at_a, at_b = end_a <= params.corner_end, end_b <= params.corner_end
    is_l = at_a & at_b
    is_t = (at_a & inside_b) | (at_b & inside_a)
    valid = ok[i] & ok[j] & (sin > jnp.sin(jnp.pi / 4)) & (is_l | is_t)
    return valid, jnp.where(valid[:, None], p, 0.0), jnp.where(is_l, 0, 1).astype(jnp.int32)


def _candidate_components(idx: jax.Array, h: int, w: int, max_iters: int = 64):
    """8-connected components of the candidate pixels listed in ``idx`` (C,) (flat
    indices of the (h, w) image, h * w for an empty slot): (C,) int32 component ids,
    the smallest list position in each component. The list's neighbour pairs are merged
    by the hooking union-find of ``blobs.union_find``: a long winding line (the field's
    border across the image) needs a few rounds, where min-label propagation needs one
    per few pixels of its length."""
    c = idx.shape[0]
    pos = jnp.arange(c, dtype=jnp.int32)
    grid = jnp.full(h * w + 1, c, jnp.int32).at[idx].set(pos)[: h * w].reshape(h, w)
    grid = jnp.pad(grid, 1, constant_values=c)
    v, u = jnp.minimum(idx, h * w - 1) // w + 1, jnp.minimum(idx, h * w - 1) % w + 1
    nbr = jnp.stack([grid[v + dv, u + du] for dv, du in DIRECTIONS], -1)  # (C, 8)
    nbr = jnp.where((idx < h * w)[:, None], nbr, c)  # empty slots link to nothing
    a = jnp.broadcast_to(pos[:, None], nbr.shape).reshape(-1)
    b = nbr.reshape(-1)
    root, _, _ = blobs.union_find(a, b, b < c, c + 1, max_iters)
    return root[:c]


def detect_lines(
    classes: jax.Array,
    pose: jax.Array,
    params: LineParams = DEFAULT_LINE_PARAMS,
    intr: camera.Intrinsics = camera.ERS7,
) -> LinePercepts:
    """Field lines and their corners in a (H, W) class image seen from ``pose``."""
    ends, count = _grow_lines(line_candidates(reduce_half(classes), params.reach), params)
    ends, valid = _merge(ends, count >= params.min_pixels, params)
    image_ends = ends * 2.0  # half-size to full-size image coordinates
    ground, g_ok = camera.pixel_to_ground(pose, image_ends, intr)
    ground_ok = valid & g_ok.all(-1)
    corner_valid, corner, kind = _corners(ground, ground_ok, params)
    return LinePercepts(
        valid=valid,
        count=count,
        image_ends=image_ends,
        ground_ends=ground,
        ground_ok=ground_ok,
        corner_valid=corner_valid,
        corner=corner,
        corner_kind=kind,
    )
