"""Object recognition from blobs (report section 4.4.2-4.4.3): ball, goals, beacons, obstacles.

All positions are in the frame of the camera pose given (``frame_from_camera``, z = 0
the floor); with the robot-frame pose they are relative to the robot, metres.

- Ball: the largest dense orange blob. Its border pixels (pixels of the blob with a
  4-neighbour outside it, not on the image edge, where the silhouette is cut; looked
  for only in a window over the blob's bounding box, see ``ball_border``) are
  binned by angle around the blob centroid; the farthest border pixel of each bin is
  kept, and the circle through each of 16 triples of bins about 120 degrees apart is
  averaged (the image centre and radius). The ball's centre lies on the axis of the
  cone of rays through those border points (``fit_ball_cone``: exact for a sphere, also
  when the image edge cuts it, where the image circle is pulled toward the visible
  part); that axis meets the plane z = ball radius at the ball; where it does not (a
  ball above the camera's horizon), the range from the cone's angle is used instead.
- Beacons: a pink blob stacked on (or under) a yellow or sky-blue blob, identified by
  the band order (``field.BEACON_BANDS``). Range from the angle the two bands subtend,
  knowing their heights, so a near-horizontal view still works; bands cut by the image
  edge are not used.
- Goals: the largest yellow / sky-blue blob not used by a beacon. The lowest goal pixel
  of each column whose pixel below is carpet or line (so not hidden by a robot or the
  image edge) is the goal's foot there; on the floor these feet trace the goal's front
  (the goal line, between the posts) and, seen from beyond a post, the goal's side
  running back from the near post. Where the foot farthest from the chord between the
  outermost feet lies well off it at about a right angle, it is the near post and the
  longer leg is the front; otherwise the outermost feet are the posts. Each post's
  range comes from the angle its column subtends, knowing the goal's height. A post is fully
  visible when its column is grounded, its top is inside the image, and the goal does
  not touch the image edge or a non-floor pixel beside it.
- Obstacles (unspecified objects): red and dark-blue blobs; the floor points under
  their lowest-left and lowest-right pixels give the obstacle's front edge.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aibojax import field as fieldlib
from aibojax.field import ColorClass, Field
from aibojax.types import BallPercept, LandmarkPercepts, ObstaclePercepts
from aibojax.vision import camera
from aibojax.vision.blobs import BLOB_CLASSES, Blobs

NUM_BINS = 16
TRIPLE_STEP = 5  # bins i, i + 5, i + 10 of 16: about 112 degrees apart
BALL_WINDOW = 48  # grid points per side of the circle fit's window (pixels up to 48 wide)


# An L of foot points (near post) needs its vertex this far off the chord: metres
# plus a fraction of the range (one pixel row covers about range^2 / height / 200 m).
POST_KINK_ABS = 0.08
POST_KINK_REL = 0.05
FOOT_LOOK = 4  # rows below a goal's lowest pixel searched for the carpet


def _slot(c: ColorClass) -> int:
    return BLOB_CLASSES.index(c)


def _is_floor(classes: jax.Array) -> jax.Array:
    """Class ids of the carpet or its lines (what lies at the foot of a goal)."""
    return (classes == ColorClass.GREEN) | (classes == ColorClass.WHITE)


def _circumcircle(p1, p2, p3):
    """Circle through three (..., 2) points: centre (..., 2), radius (...), ok (...)."""
    ax, ay = p1[..., 0], p1[..., 1]
    bx, by = p2[..., 0], p2[..., 1]
    cx, cy = p3[..., 0], p3[..., 1]
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    ok = jnp.abs(d) > 1.0  # twice the triangle area in pixels^2, rejects collinear triples
    sd = jnp.where(ok, d, 1.0)
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / sd
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / sd
    centre = jnp.stack([ux, uy], -1)
    return centre, jnp.linalg.norm(p1 - centre, axis=-1), ok


def ball_border(
    labels: jax.Array,
    label: jax.Array,
    centroid: jax.Array,
    bbox: jax.Array,
    window: int = BALL_WINDOW,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The silhouette points of the blob ``label`` in a (H, W) label image: per angle
    bin about its (2,) ``centroid``, the farthest border pixel.

    Only a ``window`` x ``window`` grid over the blob's (4,) ``bbox`` (u_min, v_min,
    u_max, v_max) is looked at: every pixel of it when the box fits (the same border as
    a whole-image scan), else every k-th pixel with the smallest k that covers the box,
    the border then taken between grid neighbours k pixels apart.

    Returns points (``NUM_BINS``, 2) image coordinates, has (``NUM_BINS``,) bool (the
    bin has a border pixel) and the grid step k () int32 (pixels).
    """
    h, w = labels.shape
    extent = jnp.maximum(bbox[2] - bbox[0], bbox[3] - bbox[1]) + 1
    stride = jnp.maximum(-(-extent // window), 1)
    # Grid points -1 .. window around the box corner, so each point has its neighbours.
    steps = jnp.arange(-1, window + 1) * stride
    v, u = jnp.meshgrid(bbox[1] + steps, bbox[0] + steps, indexing="ij")
    in_image = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    inside = in_image & (labels[jnp.clip(v, 0, h - 1), jnp.clip(u, 0, w - 1)] == label)
    # Off the image counts as inside: the silhouette is cut there, not bounded.
    out = ~inside & in_image
    outside_nb = out[:-2, 1:-1] | out[2:, 1:-1] | out[1:-1, :-2] | out[1:-1, 2:]
    v, u = v[1:-1, 1:-1], u[1:-1, 1:-1]
    on_edge = (u == 0) | (u == w - 1) | (v == 0) | (v == h - 1)
    border = inside[1:-1, 1:-1] & outside_nb & ~on_edge
    xy = jnp.stack([u + 0.5, v + 0.5], -1).astype(jnp.float32)
    rel = xy - centroid
    dist = jnp.linalg.norm(rel, axis=-1)
    bins = (
        jnp.floor(
            (jnp.arctan2(rel[..., 1], rel[..., 0]) + jnp.pi) / (2 * jnp.pi) * NUM_BINS
        ).astype(jnp.int32)
        % NUM_BINS
    )
    # Farthest border pixel per bin as one integer max: distance (1/64 px) then grid index.
    npix = window * window
    key = jnp.where(
        border,
        jnp.round(dist * 64).astype(jnp.int32) * npix + jnp.arange(npix).reshape(window, window),
        -1,
    )
    best_key = jnp.max(jnp.where(bins == jnp.arange(NUM_BINS)[:, None, None], key, -1), axis=(1, 2))
    best = jnp.maximum(best_key, 0) % npix
    return xy.reshape(-1, 2)[best], best_key >= 0, stride


def fit_ball_circle(pts: jax.Array, has: jax.Array, stride: jax.Array):
    """The ball's circle in the image through its border points (``ball_border``'s
    points (``NUM_BINS``, 2), flags (``NUM_BINS``,) and grid step): the average of the
    circles through triples of bins about 120 degrees apart (Impossibles 2007 report,
    section 4.4.2).

    Returns centre (2,) image coordinates, radius () pixels, ok () bool (at least one
    non-degenerate triple).
    """
    i = jnp.arange(NUM_BINS)
    j, k = (i + TRIPLE_STEP) % NUM_BINS, (i + 2 * TRIPLE_STEP) % NUM_BINS
    centre, radius, ok = _circumcircle(pts[i], pts[j], pts[k])
    ok = ok & has[i] & has[j] & has[k]
    n = jnp.maximum(ok.sum(), 1)
    centre = jnp.where(ok[:, None], centre, 0.0).sum(0) / n
    # Border pixel centres lie half a pixel inside the silhouette (half a grid step on
    # a coarser grid: the silhouette lies anywhere up to a step beyond them).
    radius = jnp.where(ok, radius, 0.0).sum() / n + 0.5 * stride
    return centre, radius, ok.any()


# The silhouette cone's fit needs its border points' rays to spread this much across
# (the second-smallest eigenvalue of their scatter, rad^2; the smallest lies along the
# axis): points on a short arc, or a ball a few pixels wide, leave the axis undetermined
# (1e-4 is a ball under 3 pixels in radius seen whole).
CONE_MIN_SPREAD = 1e-4


def fit_ball_cone(pose: jax.Array, points: jax.Array, has: jax.Array,
                  intr: camera.Intrinsics = camera.ERS7) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The ball's silhouette cone from its border points.

    A sphere seen by a pinhole camera is outlined by the rays tangent to it: a circular
    cone about the ray to its centre, of half-angle asin(radius / distance). Its image
    is an ellipse whose centre is not the centre's image (far off it for a near ball
    off the image centre), and the part of it a cut ball shows pulls a circle fitted in
    the image toward the visible side; the cone's axis is exact from any three points
    of the outline. The unit rays d_i through the points (``NUM_BINS``, 2) image
    coordinates, those flagged in ``has``, satisfy d_i . u = cos(alpha) for the axis u
    and half-angle alpha: w = u / cos(alpha) solves the linear least squares
    d_i . w = 1.

    Returns axis (3,) unit direction in the pose's frame, half-angle () rad, ok () bool
    (at least three points spread round the cone, ``CONE_MIN_SPREAD``).
    """
    rays = camera.pixel_rays(pose, points, intr)
    rays = rays / jnp.linalg.norm(rays, axis=-1, keepdims=True)
    wt = has.astype(rays.dtype)
    n = jnp.maximum(wt.sum(), 1.0)
    mean = (wt[:, None] * rays).sum(0) / n
    spread = jnp.linalg.eigvalsh(
        (wt[:, None, None] * (rays - mean)[:, :, None] * (rays - mean)[:, None, :]).sum(0) / n)
    normal = (wt[:, None, None] * rays[:, :, None] * rays[:, None, :]).sum(0)
    w = jnp.linalg.solve(normal + 1e-9 * jnp.eye(3, dtype=rays.dtype), (wt[:, None] * rays).sum(0))
    norm = jnp.linalg.norm(w)
    ok = (has.sum() >= 3) & (spread[1] > CONE_MIN_SPREAD) & jnp.isfinite(norm) & (norm > 1.0)
    axis = w / jnp.where(ok, norm, 1.0)
    half = jnp.arccos(jnp.clip(1.0 / jnp.where(ok, norm, 2.0), -1.0, 1.0))
    return axis, half, ok


def recognise_ball(
    blobs: Blobs,
    labels: jax.Array,
    pose: jax.Array,
    f: Field = fieldlib.DEFAULT_FIELD,
    intr: camera.Intrinsics = camera.ERS7,
) -> BallPercept:
    """The ball from the largest valid orange blob (see module docstring)."""
    s = _slot(ColorClass.ORANGE)
    valid = blobs.valid[s]
    k = jnp.argmax(valid)  # slots are sorted by area: the first valid is the largest
    found = valid[k]
    pts, has, stride = ball_border(labels, blobs.label[s, k], blobs.centroid[s, k],
                                   blobs.bbox[s, k])
    centre, radius, ok = fit_ball_circle(pts, has, stride)
    centre = jnp.where(ok, centre, blobs.centroid[s, k])
    radius = jnp.where(ok, radius, jnp.sqrt(blobs.area[s, k] / jnp.pi))
    ang = jnp.arctan(radius / jnp.sqrt(intr.fx * intr.fy))
    # The ball's centre lies on the silhouette cone's axis (``fit_ball_cone``; the
    # border points lie half a grid step inside the outline, which narrows the cone
    # about the same axis); without a cone, on the ray through the circle's centre.
    axis, half, cone_ok = fit_ball_cone(pose, pts, has, intr)
    ray = jnp.where(cone_ok, axis, camera.pixel_rays(pose, centre, intr))
    ang = jnp.where(cone_ok, half + 0.5 * stride / jnp.sqrt(intr.fx * intr.fy), ang)
    rng = f.ball_radius / jnp.maximum(jnp.sin(ang), 1e-6)
    on_plane, plane_ok = camera.ray_to_plane(pose, ray, f.ball_radius)
    by_size = pose[:3, 3] + rng * ray / jnp.linalg.norm(ray)
    position = jnp.where(plane_ok, on_plane, by_size)
    return BallPercept(
        found=found,
        position=jnp.where(found, position, 0.0),
        centre=centre,
        radius=radius,
        range_from_size=rng,
    )


def _elevation(pose, xy, intr):
    d = camera.pixel_rays(pose, xy, intr)
    return jnp.arctan2(d[..., 2], jnp.linalg.norm(d[..., :2], axis=-1)), d


def _range_from_heights(e_top, e_bottom, z_top, z_bottom, cam_z):
    """Horizontal distance d to a vertical extent [z_bottom, z_top] subtending elevations
    e_top > e_bottom: the root of tan(e_top - e_bottom) = (a - b) d / (d^2 + a b) (a, b
    the heights above the camera) that best explains e_top."""
    a, b = z_top - cam_z, z_bottom - cam_z
    t = jnp.maximum(jnp.tan(e_top - e_bottom), 1e-6)
    disc = jnp.sqrt(jnp.maximum((a - b) ** 2 - 4 * t * t * a * b, 0.0))
    roots = jnp.stack([((a - b) + disc) / (2 * t), ((a - b) - disc) / (2 * t)])
    err = jnp.abs(jnp.arctan2(a, jnp.maximum(roots, 1e-6)) - e_top)
    err = jnp.where(roots > 0, err, jnp.inf)
    return roots[jnp.argmin(err)]


def _stacked(blobs: Blobs, upper, lower):
    """(K, K) bool: blob i of slot ``upper`` sits on blob j of slot ``lower``."""
    bu, bl = blobs.bbox[upper][:, None], blobs.bbox[lower][None]
    overlap = jnp.minimum(bu[..., 2], bl[..., 2]) - jnp.maximum(bu[..., 0], bl[..., 0]) + 1
    narrow = jnp.minimum(bu[..., 2] - bu[..., 0], bl[..., 2] - bl[..., 0]) + 1
    height = jnp.maximum(bu[..., 3] - bu[..., 1], bl[..., 3] - bl[..., 1]) + 1
    gap = bl[..., 1] - bu[..., 3]
    stacked = (overlap >= narrow // 2) & (gap >= -height // 2) & (gap <= height // 2 + 2)
    return stacked & blobs.valid[upper][:, None] & blobs.valid[lower][None]


def _beacon(blobs: Blobs, pose, upper, lower, f: Field, intr):
    """One beacon from its top two bands: found, (2,) position, (i, j) blob slots used."""
    pairs = _stacked(blobs, upper, lower)
    flat = jnp.argmax(pairs.reshape(-1))
    i, j = flat // pairs.shape[1], flat % pairs.shape[1]
    top_box, bottom_box = blobs.bbox[upper, i], blobs.bbox[lower, j]
    # Bands cut by the image edge would give a wrong subtended angle.
    inside = (top_box[1] > 0) & (bottom_box[3] < intr.height - 1)
    inside &= jnp.minimum(top_box[0], bottom_box[0]) > 0
    inside &= jnp.maximum(top_box[2], bottom_box[2]) < intr.width - 1
    ok = pairs[i, j] & inside
    bands = fieldlib.beacon_band_ranges(f)
    u_mid = 0.25 * (top_box[0] + top_box[2] + bottom_box[0] + bottom_box[2]) + 0.5
    e_top, d_top = _elevation(pose, jnp.stack([u_mid, top_box[1] * 1.0]), intr)
    e_bot, _ = _elevation(pose, jnp.stack([u_mid, bottom_box[3] + 1.0]), intr)
    dist = _range_from_heights(e_top, e_bot, bands[0, 1], bands[1, 0], pose[2, 3])
    heading = d_top[:2] / jnp.maximum(jnp.linalg.norm(d_top[:2]), 1e-9)
    position = pose[:2, 3] + (dist + f.beacon_radius) * heading
    return ok, jnp.where(ok, position, 0.0), i, j


def _goal_posts(mine, classes, pose, f: Field, intr):
    """Left and right post of the goal whose pixels are ``mine`` (H, W) bool.

    Returns posts (2, 2) floor points (left, right in the image), visible (2,) bool
    (fully visible, see module docstring), ok () bool (two distinct grounded feet).
    """
    h, w = mine.shape
    cols = jnp.arange(w)
    rows = jnp.arange(h)[:, None]
    has = mine.any(0)
    bottom = jnp.max(jnp.where(mine, rows, -1), axis=0)
    # Carpet right below the lowest goal pixel (past at most a few pixels of line):
    # white alone is the wall behind the goal, anything else hides the foot.
    below = classes[jnp.clip(bottom[None] + jnp.arange(1, FOOT_LOOK + 1)[:, None], 0, h - 1), cols]
    carpet = jnp.cumprod(_is_floor(below), axis=0).astype(bool) & (below == ColorClass.GREEN)
    grounded = has & (bottom < h - FOOT_LOOK) & carpet.any(0)
    # The goal's outermost columns are often partly covered (mixed pixels, not all of
    # the goal's colour): their lowest goal pixel lies above the foot. Drop such a
    # column when its bottom is over a row above its inner neighbour's.
    a0, b0 = jnp.argmax(has), w - 1 - jnp.argmax(has[::-1])
    ragged = jnp.zeros(w, bool)
    ragged = ragged.at[a0].set(bottom[a0] < bottom[jnp.minimum(a0 + 1, w - 1)] - 1)
    ragged = ragged.at[b0].set(bottom[b0] < bottom[jnp.maximum(b0 - 1, 0)] - 1)
    feet, below_horizon = camera.pixel_to_ground(
        pose, jnp.stack([cols + 0.5, bottom + 1.0], -1).astype(jnp.float32), intr
    )
    use = grounded & below_horizon & ~ragged
    a = jnp.argmax(use)
    b = w - 1 - jnp.argmax(use[::-1])
    pa, pb = feet[a], feet[b]
    chord = pb - pa
    length = jnp.maximum(jnp.linalg.norm(chord), 1e-6)
    rel = feet - pa
    dev = jnp.where(use, jnp.abs(rel[:, 0] * chord[1] - rel[:, 1] * chord[0]) / length, -1.0)
    v = jnp.argmax(dev)
    pv = feet[v]
    leg_a, leg_b = pa - pv, pb - pv
    la, lb = jnp.linalg.norm(leg_a), jnp.linalg.norm(leg_b)
    cos = jnp.sum(leg_a * leg_b) / jnp.maximum(la * lb, 1e-9)
    kink = (dev[v] > POST_KINK_ABS + POST_KINK_REL * jnp.linalg.norm(pv)) & (jnp.abs(cos) < 0.5)
    # With a kink the front is the longer leg, from the near post (the vertex) onward.
    left = jnp.where(kink & (lb > la), v, a)
    right = jnp.where(kink & (la >= lb), v, b)
    ends = jnp.stack([left, right])
    # An outermost post is whole when it is (next to) the goal's outermost column, that
    # column is off the image edge, and the pixel beside its foot is floor (no robot or
    # ball hides the post's edge).
    edge = jnp.stack([a0, b0])
    outside = jnp.clip(edge + jnp.array([-1, 1]), 0, w - 1)
    beside = _is_floor(classes[bottom[ends], outside]) & (edge > 0) & (edge < w - 1)
    outer_ok = (jnp.abs(ends - edge) <= 1) & beside
    extreme = ends == jnp.stack([a, b])
    # Range from the angle the post's height subtends (as for beacons): at a few metres
    # a pixel row of floor spans more than 10% of the range, the post's height does not.
    # The post's top is where the goal ends going up the image of the vertical through
    # its foot (a column only when the camera has no roll), a pixel inside the goal.
    foot_px = jnp.stack([ends + 0.5, bottom[ends] + 1.0], -1)
    start = foot_px + jnp.array([[1.0, 0.0], [-1.0, 0.0]])
    foot3 = jnp.concatenate([feet[ends], jnp.zeros((2, 1))], -1)
    ends_px, _ = camera.ground_to_pixel(
        pose, jnp.stack([foot3, foot3 + jnp.array([0.0, 0.0, f.goal_height])], 1), intr
    )
    up = ends_px[:, 1] - ends_px[:, 0]
    up = up / jnp.maximum(jnp.linalg.norm(up, axis=-1, keepdims=True), 1e-9)
    steps = jnp.arange(h, dtype=jnp.float32) + 0.5
    along = start[:, None] + steps[None, :, None] * up[:, None]  # (2, h, 2)
    su, sv = jnp.floor(along[..., 0]).astype(jnp.int32), jnp.floor(along[..., 1]).astype(jnp.int32)
    in_image = (su >= 0) & (su < w) & (sv >= 0) & (sv < h)
    inside = in_image & mine[jnp.clip(sv, 0, h - 1), jnp.clip(su, 0, w - 1)]
    # The first sample off the goal once on it (the foot's pixel may lie just below).
    off = (jnp.cumsum(inside, axis=1) > 0) & ~inside
    run = jnp.argmax(off, axis=1)
    top_px = start + run[:, None] * up
    top_cut = ~off.any(1) | ~in_image[jnp.arange(2), run] | (jnp.argmax(inside, axis=1) > 2)
    visible = use[ends] & ~top_cut & (~extreme | outer_ok)
    e_top, _ = _elevation(pose, top_px, intr)
    e_bot, d_bot = _elevation(pose, foot_px, intr)
    dist = jax.vmap(lambda t, b: _range_from_heights(t, b, f.goal_height, 0.0, pose[2, 3]))(
        e_top, e_bot
    )
    flat = d_bot[:, :2]
    heading = flat / jnp.maximum(jnp.linalg.norm(flat, axis=-1, keepdims=True), 1e-9)
    posts = pose[:2, 3] + dist[:, None] * heading
    return posts, visible, use.any() & (a < b)


def recognise_landmarks(
    blobs: Blobs,
    labels: jax.Array,
    classes: jax.Array,
    pose: jax.Array,
    f: Field = fieldlib.DEFAULT_FIELD,
    intr: camera.Intrinsics = camera.ERS7,
) -> LandmarkPercepts:
    """Beacons by band order, then goals (their posts) from the remaining goal-coloured
    blobs; ``labels`` (H, W) int32 blob labels and ``classes`` (H, W) the class image."""
    pink = _slot(ColorClass.PINK)
    upper = jnp.asarray([_slot(a) for a, _, _ in fieldlib.BEACON_BANDS])
    lower = jnp.asarray([_slot(b) for _, b, _ in fieldlib.BEACON_BANDS])
    found, positions, i, j = jax.vmap(lambda up, lo: _beacon(blobs, pose, up, lo, f, intr))(
        upper, lower
    )
    # The goal-coloured band of a found beacon is no goal.
    other = jnp.where(upper == pink, lower, upper)
    k_other = jnp.where(upper == pink, j, i)
    capacity = blobs.valid.shape[1]
    used = jnp.zeros((len(BLOB_CLASSES), capacity), bool)
    used = used.at[other, k_other].max(found)

    def goal(s):
        cand = blobs.valid[s] & ~used[s]
        k = jnp.argmax(cand)
        posts, visible, ok = _goal_posts(labels == blobs.label[s, k], classes, pose, f, intr)
        ok = cand[k] & ok
        return ok, jnp.where(ok, posts, 0.0), visible & ok

    goals_found, posts, post_visible = jax.vmap(goal)(
        jnp.asarray([_slot(ColorClass.YELLOW), _slot(ColorClass.SKY_BLUE)])
    )
    return LandmarkPercepts(
        goals_found=goals_found,
        goals=posts.mean(1),
        posts=posts,
        post_visible=post_visible,
        beacons_found=found,
        beacons=positions,
    )


def recognise_obstacles(
    blobs: Blobs, pose: jax.Array, per_team: int = 4, intr: camera.Intrinsics = camera.ERS7
) -> ObstaclePercepts:
    """Front edges of red and dark-blue blobs on the floor, ``per_team`` slots each."""
    slots = jnp.asarray([_slot(ColorClass.RED), _slot(ColorClass.DARK_BLUE)])
    valid = blobs.valid[slots, :per_team].reshape(-1)
    left_px = blobs.bottom_left[slots, :per_team].reshape(-1, 2) + jnp.array([0.0, 1.0])
    right_px = blobs.bottom_right[slots, :per_team].reshape(-1, 2) + jnp.array([1.0, 1.0])
    left, ok_l = camera.pixel_to_ground(pose, left_px, intr)
    right, ok_r = camera.pixel_to_ground(pose, right_px, intr)
    valid = valid & ok_l & ok_r
    team = jnp.repeat(jnp.arange(2, dtype=jnp.int32), per_team)
    return ObstaclePercepts(
        valid=valid,
        left=jnp.where(valid[:, None], left, 0.0),
        right=jnp.where(valid[:, None], right, 0.0),
        team=team,
    )
