"""Synthetic ERS-7 camera: per-pixel raycasting of the field scene (report section 9.2.2.2).

The scene: green carpet with 25 mm white lines and the centre circle, a white wall
around the carpet, box goals (solid boxes of the goal colour behind each goal line),
four beacons (cylinders with bands A, B, C from the top, white below C), the orange
ball, and other robots as boxes of their team colour (red or dark blue). Rays that pass
over the wall see a grey backdrop whose true class is ``UNKNOWN``.

Colours are set in RGB, converted to YCbCr, then lit: a per-frame lighting gain and a
simple Lambert term for the ball scale luminance (chroma scales with the square root of
the gain). The report's chromatic distortion observed - actual = (alpha * actual + beta)
* r^2 (r: distance to the image centre in pixels) and Gaussian sensor noise are applied
before rounding to uint8.

Everything is a pure function of explicit pytrees and vmaps over scenes.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from aibojax import field as fieldlib
from aibojax.field import ColorClass, Field
from aibojax.vision import camera
from aibojax.vision.colors import rgb_to_ycbcr

# Object ids of the per-pixel truth image.
BACKGROUND, CARPET, FIELD_LINE, WALL, BALL = 0, 1, 2, 3, 4
GOAL_IDS = (5, 6)  # yellow, sky-blue
BEACON_ID0 = 7  # 7..10 in the order of field.BEACON_NAMES
ROBOT_ID0 = 11  # 11.. in the order of Scene.robots

ROBOT_SIZE = (0.26, 0.16, 0.2)  # box length (along its yaw), width, height; metres
VISIBLE_MARGIN = 3  # pixels between a fully visible landmark and the image border

# Surface RGB per class (index = ColorClass), then the backdrop.
SURFACE_RGB = np.array(
    [
        [40, 140, 60],  # green carpet
        [235, 235, 235],  # white
        [255, 120, 0],  # orange
        [230, 220, 30],  # yellow
        [60, 170, 230],  # sky-blue
        [255, 110, 180],  # pink
        [200, 20, 30],  # red
        [20, 30, 130],  # dark blue
        [110, 100, 95],  # backdrop (UNKNOWN)
    ],
    dtype=np.float32,
)


@struct.dataclass
class RenderParams:
    """Camera colour response. alpha, beta: (3,) per component (Y, Cb, Cr), per pixel^2;
    noise_sigma: sensor noise std in 8-bit units; colours: (9, 3) YCbCr per class."""

    alpha: jax.Array
    beta: jax.Array
    noise_sigma: float
    colours: jax.Array


def default_render_params(
    alpha=(-1.2e-5, -6.0e-6, -8.0e-6), beta=(1.0e-3, 9.0e-4, 1.2e-3), noise_sigma=2.0
) -> RenderParams:
    return RenderParams(
        alpha=jnp.asarray(alpha, jnp.float32),
        beta=jnp.asarray(beta, jnp.float32),
        noise_sigma=noise_sigma,
        colours=rgb_to_ycbcr(SURFACE_RGB),
    )


@struct.dataclass
class Scene:
    """One frame's world state.

    robot_pose: (3,) observing robot (x, y, yaw) on the field, metres, radians.
    robot_from_camera: (4, 4) camera pose in the robot frame (MuJoCo camera convention).
    ball: (3,) ball centre in the world, metres.
    robots: (R, 3) other robots (x, y, yaw); robot_team: (R,) int32 0 red, 1 dark blue;
    robot_mask: (R,) bool present.
    gain: () lighting gain on luminance (1 = nominal).
    """

    robot_pose: jax.Array
    robot_from_camera: jax.Array
    ball: jax.Array
    robots: jax.Array
    robot_team: jax.Array
    robot_mask: jax.Array
    gain: jax.Array


@struct.dataclass
class Truth:
    """Ground truth of a frame, positions in the observing robot's frame (metres).

    classes, object_ids: (H, W) int32 per pixel. ball: (3,); ball_pixels: () int32;
    ball_visible: () float32 fraction of the ball's disc that is in the image and not
    hidden; goals: (2, 2) goal-mouth centres; posts: (2, 2, 2) goal posts (goal, post
    at field -y / +y); post_visible: (2, 2) bool, the post's whole height lies inside
    the image (by ``VISIBLE_MARGIN``) and nothing hides it; beacons: (4, 2);
    beacon_visible: (4,) bool, likewise for the beacon's two top bands; robots: (R, 2);
    lines: (L, 2, 2) straight field line segments; corners: (K, 2) with corner_kind (K,)
    0 = L, 1 = T.
    """

    classes: jax.Array
    object_ids: jax.Array
    ball: jax.Array
    ball_pixels: jax.Array
    ball_visible: jax.Array
    goals: jax.Array
    posts: jax.Array
    post_visible: jax.Array
    beacons: jax.Array
    beacon_visible: jax.Array
    robots: jax.Array
    lines: jax.Array
    corners: jax.Array
    corner_kind: jax.Array


@struct.dataclass
class Frame:
    """image: (H, W, 3) uint8 observed YCbCr; actual: (H, W, 3) float32 YCbCr before the
    chromatic distortion (with noise); truth: Truth."""

    image: jax.Array
    actual: jax.Array
    truth: Truth


def _rot2(yaw):
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    return jnp.array([[c, -s], [s, c]])


def world_from_robot(robot_pose: jax.Array) -> jax.Array:
    """(4, 4) transform of a robot pose (x, y, yaw) on the floor."""
    t = jnp.eye(4, dtype=jnp.float32)
    t = t.at[:2, :2].set(_rot2(robot_pose[2]))
    return t.at[:2, 3].set(robot_pose[:2])


def to_robot_frame(robot_pose: jax.Array, xy: jax.Array) -> jax.Array:
    """(..., 2) world floor points -> observing-robot frame."""
    return (xy - robot_pose[:2]) @ _rot2(robot_pose[2])


def _axis_inverse(d):
    """1 / d with |d| kept >= 1e-12 (sign-preserving), elementwise."""
    return 1.0 / jnp.where(jnp.abs(d) > 1e-12, d, 1e-12)


def _slab_box(o, d, lo, hi):
    """Entry distance of rays into an axis-aligned box, inf where missed. o: (3,) the
    rays' common origin; d: three (N,) direction components; lo, hi: (3,) corners."""
    tn, tf = -jnp.inf, jnp.inf
    for a in range(3):
        inv = _axis_inverse(d[a])
        t0, t1 = (lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv
        tn, tf = jnp.maximum(tn, jnp.minimum(t0, t1)), jnp.minimum(tf, jnp.maximum(t0, t1))
    return jnp.where((tf >= tn) & (tn > 1e-6), tn, jnp.inf)


def _sphere(o, d, c, r):
    oc = o - c
    b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]
    disc = b * b - (oc * oc).sum() + r * r
    t = -b - jnp.sqrt(jnp.maximum(disc, 0.0))
    return jnp.where((disc > 0) & (t > 1e-6), t, jnp.inf)


def _cylinder(o, d, cxy, r, z_top):
    oc = o[:2] - cxy
    a = d[0] * d[0] + d[1] * d[1]
    b = oc[0] * d[0] + oc[1] * d[1]
    disc = b * b - a * ((oc * oc).sum() - r * r)
    t = (-b - jnp.sqrt(jnp.maximum(disc, 0.0))) / jnp.maximum(a, 1e-12)
    z = o[2] + t * d[2]
    return jnp.where((disc > 0) & (t > 1e-6) & (z >= 0) & (z <= z_top), t, jnp.inf)


def _on_line(px, py, f: Field) -> jax.Array:
    """(N,) floor points given as x and y components -> (N,) bool: on a white line or the
    centre circle."""
    segments = fieldlib.line_segments(f)
    nearest = jnp.inf
    for a, b in zip(segments[:, 0], segments[:, 1], strict=True):
        ab = b - a
        t = jnp.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / (ab * ab).sum(), 0.0, 1.0)
        nearest = jnp.minimum(nearest, (px - a[0] - t * ab[0]) ** 2 + (py - a[1] - t * ab[1]) ** 2)
    circle = jnp.abs(jnp.sqrt(px * px + py * py) - f.centre_circle_radius)
    return (jnp.sqrt(nearest) <= f.line_width / 2) | (circle <= f.line_width / 2)


def _cast(o, d, scene: Scene, f: Field):
    """Nearest hit of rays in the world: (object id, class, shading), each (N,).

    o: (3,) the camera's position; d: (N, 3) unit ray directions. Every primitive is
    intersected with scalar-by-vector arithmetic on the three direction components (no
    per-ray origin copies, no matrix products), which XLA fuses into few kernels; the
    nearest hit is the argmin over the primitives, the first on a tie."""
    hl = f.length / 2
    cl, cw = f.carpet_length / 2, f.carpet_width / 2
    n = d.shape[0]
    d = (d[:, 0], d[:, 1], d[:, 2])
    ts, ids = [], []

    def keep(t, object_id):
        ts.append(t)
        ids.append(object_id)

    dz = jnp.where(jnp.abs(d[2]) > 1e-12, d[2], -1e-12)
    keep(jnp.where(d[2] < 0, -o[2] / dz, jnp.inf), CARPET)

    inv_x, inv_y = _axis_inverse(d[0]), _axis_inverse(d[1])
    t_wall = jnp.minimum((jnp.sign(inv_x) * cl - o[0]) * inv_x,
                         (jnp.sign(inv_y) * cw - o[1]) * inv_y)
    z_wall = o[2] + t_wall * d[2]
    keep(jnp.where((z_wall <= f.wall_height) & (z_wall >= 0), t_wall, jnp.inf), WALL)

    keep(_sphere(o, d, scene.ball, f.ball_radius), BALL)

    for k, s in enumerate((fieldlib.YELLOW_GOAL_SIGN, fieldlib.SKY_BLUE_GOAL_SIGN)):
        x0, x1 = sorted((s * hl, s * (hl + f.goal_depth)))
        lo = jnp.array([x0, -f.goal_width / 2, 0.0])
        hi = jnp.array([x1, f.goal_width / 2, f.goal_height])
        keep(_slab_box(o, d, lo, hi), GOAL_IDS[k])

    for k, cxy in enumerate(fieldlib.beacon_positions(f)):
        keep(_cylinder(o, d, cxy, f.beacon_radius, f.beacon_height), BEACON_ID0 + k)

    half = jnp.array(ROBOT_SIZE) / 2
    lo = jnp.array([-half[0], -half[1], 0.0])
    hi = jnp.array([half[0], half[1], ROBOT_SIZE[2]])
    for k in range(scene.robots.shape[0]):
        # The rays in the box's frame: rotate by -yaw about the robot's centre.
        c, s = jnp.cos(scene.robots[k, 2]), jnp.sin(scene.robots[k, 2])
        rel = o[:2] - scene.robots[k, :2]
        o_box = jnp.stack([rel[0] * c + rel[1] * s, rel[1] * c - rel[0] * s, o[2]])
        d_box = (d[0] * c + d[1] * s, d[1] * c - d[0] * s, d[2])
        keep(jnp.where(scene.robot_mask[k], _slab_box(o_box, d_box, lo, hi), jnp.inf),
             ROBOT_ID0 + k)

    t_all = jnp.stack(ts, axis=-1)
    which = jnp.argmin(t_all, axis=-1)
    nearest = jnp.take_along_axis(t_all, which[:, None], axis=-1)[:, 0]
    hit = jnp.isfinite(nearest)
    obj = jnp.where(hit, jnp.asarray(ids, jnp.int32)[which], BACKGROUND)
    t_hit = jnp.where(hit, nearest, 0.0)
    px, py, pz = (o[a] + t_hit * d[a] for a in range(3))
    obj = jnp.where((obj == CARPET) & _on_line(px, py, f), FIELD_LINE, obj)

    bands = fieldlib.beacon_band_ranges(f)
    band_colour = jnp.asarray(fieldlib.BEACON_BANDS, jnp.int32)  # (4, 3)
    k_beacon = jnp.clip(obj - BEACON_ID0, 0, 3)
    band = sum(((pz < bands[i, 0]) & (pz >= 0)).astype(jnp.int32) for i in range(3))
    beacon_cls = jnp.where(
        band >= 3, int(ColorClass.WHITE), band_colour[k_beacon, jnp.minimum(band, 2)]
    )

    team = scene.robot_team[jnp.clip(obj - ROBOT_ID0, 0, scene.robots.shape[0] - 1)]
    robot_cls = jnp.where(team == 0, int(ColorClass.RED), int(ColorClass.DARK_BLUE))
    cls = jnp.select(
        [
            obj == BACKGROUND,
            obj == CARPET,
            (obj == FIELD_LINE) | (obj == WALL),
            obj == BALL,
            obj == GOAL_IDS[0],
            obj == GOAL_IDS[1],
            (obj >= BEACON_ID0) & (obj < ROBOT_ID0),
        ],
        [
            jnp.full(n, int(ColorClass.UNKNOWN)),
            jnp.full(n, int(ColorClass.GREEN)),
            jnp.full(n, int(ColorClass.WHITE)),
            jnp.full(n, int(ColorClass.ORANGE)),
            jnp.full(n, int(ColorClass.YELLOW)),
            jnp.full(n, int(ColorClass.SKY_BLUE)),
            beacon_cls,
        ],
        robot_cls,
    )
    normal_z = (pz - scene.ball[2]) / f.ball_radius
    shade = jnp.where(obj == BALL, 0.7 + 0.3 * jnp.clip(normal_z, -1.0, 1.0), 1.0)
    return obj.astype(jnp.int32), cls.astype(jnp.int32), shade


def radius_image(intr: camera.Intrinsics = camera.ERS7) -> jax.Array:
    """(H, W) float32 distance of each pixel centre from the image centre, pixels."""
    xy = camera.pixel_centres(intr)
    return jnp.linalg.norm(xy - jnp.array([intr.width / 2, intr.height / 2]), axis=-1)


def apply_sensor(actual: jax.Array, params: RenderParams, key: jax.Array, intr=camera.ERS7):
    """Noise, then chromatic distortion: (H, W, 3) float YCbCr -> (noisy actual, uint8 image)."""
    noisy = actual + params.noise_sigma * jax.random.normal(key, actual.shape)
    noisy = jnp.clip(noisy, 0.0, 255.0)
    r2 = radius_image(intr)[..., None] ** 2
    observed = noisy + (params.alpha * noisy + params.beta) * r2
    return noisy, jnp.clip(jnp.round(observed), 0, 255).astype(jnp.uint8)


def render_page(
    colour: jax.Array, params: RenderParams, key: jax.Array, intr=camera.ERS7
) -> jax.Array:
    """Image of a uniformly coloured page: (3,) YCbCr actual colour -> (H, W, 3) uint8."""
    actual = jnp.broadcast_to(jnp.asarray(colour, jnp.float32), (intr.height, intr.width, 3))
    return apply_sensor(actual, params, key, intr)[1]


def _ball_visible_fraction(pose, ball, pixels, f: Field, intr):
    centre_xy, in_front = camera.ground_to_pixel(pose, ball, intr)
    dist = jnp.linalg.norm(ball - pose[:3, 3])
    ang = jnp.arcsin(jnp.clip(f.ball_radius / dist, 0.0, 1.0))
    r_px = jnp.tan(ang) * jnp.sqrt(intr.fx * intr.fy)
    expected = jnp.pi * r_px**2
    return jnp.where(in_front, jnp.clip(pixels / jnp.maximum(expected, 1.0), 0.0, 1.0), 0.0)


def _seen_whole(pose, obj, object_id, outline, probes, intr):
    """Whether an object is fully visible: its ``outline`` points (N, 3) project inside
    the image with ``VISIBLE_MARGIN`` pixels to spare, and the truth ``obj`` (H, W) ids
    at its ``probes`` (M, 3), points on its visible surface, are ``object_id`` (nothing
    hides it)."""
    xy, front = camera.ground_to_pixel(pose, outline, intr)
    m = VISIBLE_MARGIN
    inside = front & (xy[:, 0] >= m) & (xy[:, 0] <= intr.width - m)
    inside &= (xy[:, 1] >= m) & (xy[:, 1] <= intr.height - m)
    pxy, pfront = camera.ground_to_pixel(pose, probes, intr)
    u = jnp.clip(jnp.floor(pxy[:, 0]).astype(jnp.int32), 0, intr.width - 1)
    v = jnp.clip(jnp.floor(pxy[:, 1]).astype(jnp.int32), 0, intr.height - 1)
    return jnp.all(inside) & jnp.all(pfront & (obj[v, u] == object_id))


def _landmark_visibility(pose, obj, f: Field, intr):
    """post_visible (2, 2) and beacon_visible (4,) of ``Truth`` (world-frame pose)."""
    posts = fieldlib.goal_posts(f)  # (2, 2, 2): goal, post at -y / +y
    inward = jnp.array([0.04, -0.04])  # along y from each post toward the goal's middle
    dz = jnp.array([0.0, 0.0, 1.0])

    def post(goal, xy, inset):
        foot = jnp.concatenate([xy, jnp.zeros(1)])
        outline = jnp.stack([foot, foot + f.goal_height * dz])
        probe = foot + jnp.array([0.0, inset, 0.0])
        probes = jnp.stack([probe + z * f.goal_height * dz for z in (0.15, 0.5, 0.85)])
        return _seen_whole(pose, obj, GOAL_IDS[0] + goal, outline, probes, intr)

    post_visible = jax.vmap(
        lambda g: jax.vmap(lambda xy, i: post(g, xy, i))(posts[g], inward)
    )(jnp.arange(2))
    bands = fieldlib.beacon_band_ranges(f)
    cam = pose[:3, 3]

    def beacon(k, cxy):
        los = cxy - cam[:2]
        los = los / jnp.maximum(jnp.linalg.norm(los), 1e-9)
        side = jnp.array([-los[1], los[0]])
        ring = [(cxy + s * f.beacon_radius * side, z) for s in (-1, 1) for z in bands[:2].ravel()]
        outline = jnp.stack([jnp.concatenate([p, z[None]]) for p, z in ring])
        near = cxy - f.beacon_radius * los
        probes = jnp.stack(
            [
                jnp.concatenate([near + s * 0.6 * f.beacon_radius * side, bands[b].mean()[None]])
                for s in (-1, 1)
                for b in (0, 1)
            ]
        )
        return _seen_whole(pose, obj, BEACON_ID0 + k, outline, probes, intr)

    beacon_visible = jax.vmap(beacon)(jnp.arange(4), fieldlib.beacon_positions(f))
    return post_visible, beacon_visible


def _unit_rays(pose: jax.Array, intr: camera.Intrinsics) -> jax.Array:
    """(H * W, 3) unit directions, in the world, of the rays through every pixel centre
    (row-major), as ``camera.pixel_rays``. Written as scaled columns of the rotation
    rather than a matrix product: on a GPU a float32 product runs at TF32 precision by
    default, which would bend the rays by about 1e-3."""
    xy = camera.pixel_centres(intr).reshape(-1, 2)
    m = (xy[:, 0] - intr.width / 2) / intr.fx
    n = (intr.height / 2 - xy[:, 1]) / intr.fy
    rot = pose[:3, :3]
    d = m[:, None] * rot[:, 0] + n[:, None] * rot[:, 1] - rot[:, 2]
    return d / jnp.sqrt((d * d).sum(-1, keepdims=True))


def render(
    scene: Scene,
    params: RenderParams,
    key: jax.Array,
    f: Field = fieldlib.DEFAULT_FIELD,
    intr: camera.Intrinsics = camera.ERS7,
) -> Frame:
    """Render one camera frame with its ground truth (see module docstring)."""
    pose = world_from_robot(scene.robot_pose) @ scene.robot_from_camera
    obj, cls, shade = _cast(pose[:3, 3], _unit_rays(pose, intr), scene, f)

    base = params.colours[cls]
    lum = scene.gain * shade
    actual = jnp.stack(
        [
            base[:, 0] * lum,
            128 + (base[:, 1] - 128) * jnp.sqrt(lum),
            128 + (base[:, 2] - 128) * jnp.sqrt(lum),
        ],
        axis=-1,
    ).reshape(intr.height, intr.width, 3)
    noisy, image = apply_sensor(actual, params, key, intr)

    ball_pixels = (obj == BALL).sum()
    post_visible, beacon_visible = _landmark_visibility(
        pose, obj.reshape(intr.height, intr.width), f, intr
    )
    corners, kind = fieldlib.line_corners(f)
    segs = fieldlib.line_segments(f)
    truth = Truth(
        classes=cls.reshape(intr.height, intr.width),
        object_ids=obj.reshape(intr.height, intr.width),
        ball=jnp.concatenate([to_robot_frame(scene.robot_pose, scene.ball[:2]), scene.ball[2:]]),
        ball_pixels=ball_pixels.astype(jnp.int32),
        ball_visible=_ball_visible_fraction(pose, scene.ball, ball_pixels, f, intr),
        goals=to_robot_frame(scene.robot_pose, fieldlib.goal_centres(f)),
        posts=to_robot_frame(scene.robot_pose, fieldlib.goal_posts(f)),
        post_visible=post_visible,
        beacons=to_robot_frame(scene.robot_pose, fieldlib.beacon_positions(f)),
        beacon_visible=beacon_visible,
        robots=to_robot_frame(scene.robot_pose, scene.robots[:, :2]),
        lines=to_robot_frame(scene.robot_pose, segs),
        corners=to_robot_frame(scene.robot_pose, corners),
        corner_kind=kind,
    )
    return Frame(image=image, actual=noisy, truth=truth)


def random_scene(
    key: jax.Array,
    num_robots: int = 3,
    f: Field = fieldlib.DEFAULT_FIELD,
    gain_range=(0.75, 1.25),
    ball_near: float = 0.7,
) -> Scene:
    """A random frame: observer anywhere on the field with a random head pose, the ball
    (with probability ``ball_near``) placed within 2 m in front of the camera, robots
    scattered around, lighting gain uniform in ``gain_range``."""
    k = jax.random.split(key, 10)
    hl, hw = f.length / 2, f.width / 2
    pose = jnp.stack(
        [
            jax.random.uniform(k[0], (), minval=-hl, maxval=hl),
            jax.random.uniform(k[1], (), minval=-hw, maxval=hw),
            jax.random.uniform(k[2], (), minval=-jnp.pi, maxval=jnp.pi),
        ]
    )
    height = jax.random.uniform(k[3], (), minval=0.1, maxval=0.3)
    pan = jax.random.uniform(k[4], (), minval=-1.2, maxval=1.2)
    tilt = jax.random.uniform(k[5], (), minval=-0.9, maxval=-0.05)
    roll = jax.random.uniform(k[6], (), minval=-0.3, maxval=0.3)
    cam = camera.camera_pose(jnp.stack([0.05, 0.0, height]), pan, tilt, roll)

    kb = jax.random.split(k[7], 4)
    near_r = jax.random.uniform(kb[0], (), minval=0.25, maxval=2.0)
    near_a = pan + jax.random.uniform(kb[1], (), minval=-0.45, maxval=0.45)
    near_xy = pose[:2] + _rot2(pose[2]) @ (near_r * jnp.stack([jnp.cos(near_a), jnp.sin(near_a)]))
    far_xy = jax.random.uniform(kb[2], (2,), minval=-1.0, maxval=1.0) * jnp.array([hl, hw])
    ball_xy = jnp.where(jax.random.uniform(kb[3]) < ball_near, near_xy, far_xy)
    ball_xy = jnp.clip(ball_xy, -jnp.array([hl, hw]) + 0.05, jnp.array([hl, hw]) - 0.05)
    ball = jnp.concatenate([ball_xy, jnp.array([f.ball_radius])])

    kr = jax.random.split(k[8], 3)
    robots = jnp.concatenate(
        [
            jax.random.uniform(kr[0], (num_robots, 2), minval=-1.0, maxval=1.0)
            * jnp.array([hl, hw]),
            jax.random.uniform(kr[1], (num_robots, 1), minval=-jnp.pi, maxval=jnp.pi),
        ],
        axis=-1,
    )
    # Robots overlapping the observer or the ball are left out.
    clear = (jnp.linalg.norm(robots[:, :2] - pose[:2], axis=-1) > 0.35) & (
        jnp.linalg.norm(robots[:, :2] - ball_xy, axis=-1) > 0.3
    )
    team = jax.random.bernoulli(kr[2], 0.5, (num_robots,)).astype(jnp.int32)
    gain = jax.random.uniform(k[9], (), minval=gain_range[0], maxval=gain_range[1])
    return Scene(
        robot_pose=pose,
        robot_from_camera=cam,
        ball=ball,
        robots=robots,
        robot_team=team,
        robot_mask=clear,
        gain=gain,
    )


@jax.jit
def render_batch(scenes: Scene, params: RenderParams, keys: jax.Array) -> Frame:
    """``render`` over a batch of scenes (leading axis B) and keys (B, 2), jitted."""
    return jax.vmap(render, in_axes=(0, None, 0))(scenes, params, keys)


@functools.partial(jax.jit, static_argnums=(0, 2))
def random_scenes(batch: int, key: jax.Array, gain_range: tuple = (0.75, 1.25)) -> Scene:
    """``batch`` scenes of ``random_scene`` (leading axis B)."""
    scene_fn = functools.partial(random_scene, gain_range=gain_range)
    return jax.vmap(scene_fn)(jax.random.split(key, batch))


def random_frames(
    batch: int, params: RenderParams, key: jax.Array, gain_range: tuple = (0.75, 1.25)
) -> tuple[Scene, Frame]:
    """``batch`` random scenes and their rendered frames (one compiled render per size)."""
    k_scene, k_render = jax.random.split(key)
    scenes = random_scenes(batch, k_scene, gain_range)
    return scenes, render_batch(scenes, params, jax.random.split(k_render, batch))
