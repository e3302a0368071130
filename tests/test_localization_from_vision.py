"""Vision percepts -> landmark observations on rendered frames with known truth.

Percepts come from the renderer's truth class images (the colour tables are tested in
test_vision_pipeline), so these tests measure the geometry: beacons and fully visible
goal posts within ``MAX_RANGE`` found, within 10% in distance and 3 degrees in bearing;
line feet and corners (with their orientation, within 10 degrees) against the field's
true lines and corners.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax.localization import observations_from_vision
from aibojax.localization.observation import field_features
from aibojax.localization.pwl import wrap_angle
from aibojax.vision import camera, pipeline, render

N_RANDOM = 48
# Metres: landmarks are asserted up to here. Beyond, a goal post (0.3 m) spans a dozen
# pixel rows or fewer and two rows of error exceed 10% of its range.
MAX_RANGE = 3.5


def _scene(x, y, tx, ty, height=0.2, tilt=-0.12):
    """Observer at (x, y) facing the field point (tx, ty), nothing else on the field."""
    return render.Scene(
        robot_pose=jnp.array([x, y, np.arctan2(ty - y, tx - x)], jnp.float32),
        robot_from_camera=camera.camera_pose(jnp.array([0.05, 0.0, height]), 0.0, tilt),
        ball=jnp.array([0.0, 0.0, -1.0]),
        robots=jnp.zeros((3, 3)),
        robot_team=jnp.zeros(3, jnp.int32),
        robot_mask=jnp.zeros(3, bool),
        gain=jnp.float32(1.0),
    )


# Goals head-on and from beyond either post (the goal's side then shows), both goals;
# beacons from the field.
POSED = [
    (1.0, 0.0, 2.7, 0.0), (1.2, 1.0, 2.7, 0.0), (1.5, -0.9, 2.7, 0.0), (0.6, 0.3, 2.7, 0.2),
    (-1.0, 0.1, -2.7, 0.0), (-1.3, -1.1, -2.7, 0.0), (-1.6, 0.8, -2.7, 0.0),
    (-0.5, -0.4, -2.7, -0.1), (0.0, 0.0, 1.35, 1.95), (-0.3, 0.5, -1.35, -1.95),
    (0.5, -0.2, 1.35, -1.95), (0.2, 0.9, -1.35, 1.95),
]


@jax.jit
def _perceive(frames, scenes):
    per = jax.vmap(lambda c, p: pipeline.perceive_classes(c, p)[0])(
        frames.truth.classes, scenes.robot_from_camera
    )
    return per, jax.vmap(observations_from_vision)(per)


@pytest.fixture(scope="module")
def observed():
    params = render.default_render_params()
    posed = jax.tree.map(lambda *a: jnp.stack(a), *[_scene(*c) for c in POSED])
    rand = render.random_scenes(N_RANDOM, jax.random.key(5))
    scenes = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), posed, rand)
    n = len(POSED) + N_RANDOM
    frames = render.render_batch(scenes, params, jax.random.split(jax.random.key(6), n))
    per, obs = _perceive(frames, scenes)
    return scenes, frames, per, jax.tree.map(np.asarray, obs)


def _true_landmarks(truth, b):
    """(kind, xy) of every fully visible beacon and goal post of frame b."""
    out = [(k, truth.beacons[b, k]) for k in range(4) if truth.beacon_visible[b, k]]
    out += [
        (4 + g, truth.posts[b, g, p]) for g in range(2) for p in range(2)
        if truth.post_visible[b, g, p]
    ]
    return [(k, np.asarray(xy)) for k, xy in out]


def test_visible_beacons_and_posts_within_10pct_and_3deg(observed):
    _, frames, _, obs = observed
    truth = jax.tree.map(np.asarray, frames.truth)
    seen = {"beacon": 0, "post": 0}
    missed = []
    for b in range(obs.lm_valid.shape[0]):
        slots = np.flatnonzero(obs.lm_valid[b])
        full = len(slots) == obs.lm_valid.shape[1]
        for kind, xy in _true_landmarks(truth, b):
            d, brg = np.hypot(*xy), np.arctan2(xy[1], xy[0])
            match = [
                s for s in slots if obs.lm_kind[b, s] == kind
                and abs(obs.lm_dist[b, s] - d) <= 0.1 * d
                and abs(float(wrap_angle(obs.lm_bearing[b, s] - brg))) <= np.radians(3)
            ]
            # Only a full set of slots may leave a visible landmark out.
            if not (match or full or d > MAX_RANGE):
                missed.append((b, kind, xy.round(2).tolist()))
            seen["beacon" if kind < 4 else "post"] += bool(match)
    assert not missed, missed
    assert seen["beacon"] >= 6 and seen["post"] >= 16, seen


def test_every_landmark_observation_is_a_true_landmark(observed):
    """No slot holds a wrong identity or a badly placed landmark (posts: either post)."""
    scenes, frames, _, obs = observed
    truth = jax.tree.map(np.asarray, frames.truth)
    wrong = []
    for b in range(obs.lm_valid.shape[0]):
        for s in np.flatnonzero(obs.lm_valid[b]):
            k = obs.lm_kind[b, s]
            cands = [truth.beacons[b, k]] if k < 4 else list(truth.posts[b, k - 4])
            brg = obs.lm_bearing[b, s]
            xy = obs.lm_dist[b, s] * np.array([np.cos(brg), np.sin(brg)])
            err = min(np.linalg.norm(xy - c) / np.linalg.norm(c) for c in cands)
            if obs.lm_dist[b, s] <= MAX_RANGE and err > 0.15:
                wrong.append((b, int(k), xy.round(2).tolist(), float(err)))
    assert not wrong, wrong


def test_lines_and_corners_match_the_field(observed):
    scenes, frames, _, obs = observed
    feats = field_features()
    truth = jax.tree.map(np.asarray, frames.truth)
    from aibojax.localization.observation import line_range_bearing

    line_err, n_lines = [], 0
    corner_err = []
    for b in range(obs.line_valid.shape[0]):
        pose = scenes.robot_pose[b]
        d_hat, b_hat = (np.asarray(a) for a in line_range_bearing(pose, feats.line_a, feats.line_b))
        for s in np.flatnonzero(obs.line_valid[b]):
            if obs.line_dist[b, s] > 2.0:
                continue
            n_lines += 1
            e = np.abs(obs.line_dist[b, s] - d_hat) + 0.3 * np.abs(
                np.asarray(wrap_angle(obs.line_bearing[b, s] - b_hat)))
            k = int(np.argmin(e))
            line_err.append((abs(obs.line_dist[b, s] - d_hat[k]),
                             abs(float(wrap_angle(obs.line_bearing[b, s] - b_hat[k])))))
        for s in np.flatnonzero(obs.corner_valid[b]):
            xy = obs.corner_dist[b, s] * np.array(
                [np.cos(obs.corner_bearing[b, s]), np.sin(obs.corner_bearing[b, s])])
            d = np.linalg.norm(truth.corners[b] - xy, axis=1)
            k = int(np.argmin(d))
            if d[k] > 0.15 or obs.corner_kind[b, s] != int(feats.corner_kind[k]):
                continue
            want = float(wrap_angle(feats.corner_dir[k] - pose[2]))
            corner_err.append(abs(float(wrap_angle(obs.corner_orient[b, s] - want))))
    line_err = np.asarray(line_err)
    print("lines", n_lines, np.median(line_err, 0), np.percentile(line_err, 90, 0))
    print("corners", len(corner_err), np.degrees(np.median(corner_err)),
          np.degrees(np.max(corner_err)))
    assert n_lines >= 10 and len(corner_err) >= 3
    assert np.median(line_err[:, 0]) <= 0.05 and np.median(line_err[:, 1]) <= np.radians(3)
    # Orientation from floor segments: within 10 degrees of the field's corner direction.
    assert np.max(corner_err) <= np.radians(10), np.degrees(corner_err)


def test_adapter_is_nan_safe_and_masks_invalid_slots(observed):
    _, _, per, _ = observed
    one = jax.tree.map(lambda a: a[0], per)
    lm = one.landmarks
    bad = one.replace(landmarks=lm.replace(
        beacons=jnp.full_like(lm.beacons, jnp.nan), beacons_found=jnp.ones(4, bool)))
    out = jax.jit(observations_from_vision)(bad)
    assert not np.any(np.asarray(out.lm_kind)[np.asarray(out.lm_valid)] < 4)
    for leaf in jax.tree.leaves(out):
        assert np.all(np.isfinite(np.asarray(leaf, np.float64)))


def _reference_observations(per):
    """NumPy reference of the adapter on one frame (finite numbers): the slots of a
    stable sort (valid first; lines by descending pixel count), each measured."""
    lm, ln = per.landmarks, per.lines
    xy = np.concatenate([lm.beacons, lm.posts.reshape(4, 2)])
    valid = np.concatenate([lm.beacons_found, (lm.post_visible & lm.goals_found[:, None])
                            .reshape(4)])
    keep = np.argsort(~valid, kind="stable")[:4]
    ok = ln.valid & ln.ground_ok
    keep_lines = np.argsort(np.where(ok, -ln.count, 1), kind="stable")[:3]
    a = ln.ground_ends[keep_lines, 0].astype(np.float64)
    d = ln.ground_ends[keep_lines, 1] - a
    feet = a - (np.sum(a * d, -1) / np.sum(d * d, -1))[:, None] * d
    pairs = np.argsort(~ln.corner_valid, kind="stable")[:2]
    i, j = np.triu_indices(ln.valid.shape[0], 1)
    orient = []
    for p in pairs:
        c = ln.corner[p].astype(np.float64)
        arms = []
        for ends in (ln.ground_ends[i[p]], ln.ground_ends[j[p]]):
            dist = np.linalg.norm(ends - c, axis=-1)
            v = ends[np.argmax(dist)] - c
            arms.append((v / np.linalg.norm(v), dist.min()))
        stem = arms[0][0] if arms[0][1] <= arms[1][1] else arms[1][0]
        v = arms[0][0] + arms[1][0] if ln.corner_kind[p] == 0 else stem
        orient.append(np.arctan2(v[1], v[0]))
    kinds = np.array([0, 1, 2, 3, 4, 4, 5, 5])
    return dict(lm_valid=valid[keep], lm_kind=kinds[keep], lm_dist=np.hypot(*xy[keep].T),
                line_valid=ok[keep_lines], line_dist=np.hypot(*feet.T),
                line_bearing=np.arctan2(feet[:, 1], feet[:, 0]),
                corner_valid=ln.corner_valid[pairs], corner_kind=ln.corner_kind[pairs],
                corner_dist=np.hypot(*ln.corner[pairs].T), corner_orient=np.array(orient))


def test_adapter_keeps_the_slots_of_a_stable_sort(observed):
    """On random percepts (flags, counts with ties, positions), the adapter's slots and
    measurements match a NumPy stable sort of every entry and its geometry."""
    _, _, per, _ = observed
    one = jax.tree.map(lambda a: np.asarray(a[0]), per)
    rng = np.random.default_rng(3)

    def rand(a):
        if a.dtype == bool:
            return rng.random(a.shape) < 0.4
        if a.dtype.kind == "i":
            return rng.integers(0, 5 if a.ndim else 2, a.shape).astype(a.dtype)
        return rng.uniform(-2.0, 2.0, a.shape).astype(a.dtype)

    frames = [jax.tree.map(rand, one) for _ in range(16)]
    frames = [f.replace(lines=f.lines.replace(corner_kind=(f.lines.corner_kind % 2)))
              for f in frames]
    got = jax.tree.map(np.asarray, jax.jit(jax.vmap(observations_from_vision))(
        jax.tree.map(lambda *a: jnp.stack(a), *frames)))
    for b, f in enumerate(frames):
        ref = _reference_observations(f)
        for name, want in ref.items():
            have = getattr(got, name)[b]
            if want.dtype.kind in "bi":
                np.testing.assert_array_equal(have, want, err_msg=name)
            else:
                np.testing.assert_allclose(have, want, atol=2e-5, err_msg=name)


def _off_field(obs, b, s, d_hat, b_hat) -> bool:
    """Line slot s of frame b is none of the field's lines (distances ``d_hat`` and
    bearings ``b_hat`` of their feet): off by more than 5 cm or 3 degrees."""
    err = np.abs(obs.line_dist[b, s] - d_hat) + 0.3 * np.abs(
        np.asarray(wrap_angle(obs.line_bearing[b, s] - b_hat)))
    k = int(np.argmin(err))
    return bool(abs(obs.line_dist[b, s] - d_hat[k]) > 0.05 or abs(float(wrap_angle(
        obs.line_bearing[b, s] - b_hat[k]))) > np.radians(3))


def test_centre_circle_arcs_are_dropped_at_the_pose_estimate():
    """Facing the centre circle from the kick-off places, line detection takes two of
    its arcs for lines (and their meeting for an L corner); at the true pose
    ``drop_centre_circle`` removes them, and every line and corner left is the field's
    (within 5 cm and 3 degrees, 15 cm for corners). A robot that is lost keeps them."""
    from aibojax.field import DEFAULT_FIELD
    from aibojax.localization.from_vision import drop_centre_circle
    from aibojax.localization.observation import line_range_bearing

    feats = field_features()
    radius = DEFAULT_FIELD.centre_circle_radius
    posed = [(0.8, 0.0, 0.0, 0.0), (-0.8, 0.0, 0.0, 0.0), (0.6, 0.25, 0.0, 0.0),
             (0.1, -0.7, 0.0, 0.0)]
    scenes = jax.tree.map(lambda *a: jnp.stack(a), *[_scene(*c) for c in posed])
    frames = render.render_batch(scenes, render.default_render_params(),
                                 jax.random.split(jax.random.key(8), len(posed)))
    per, before = _perceive(frames, scenes)
    poses = scenes.robot_pose

    @jax.jit
    def dropped(per, trusted):
        lines = jax.vmap(drop_centre_circle, in_axes=(0, 0, None, None))(
            per.lines, poses, radius, trusted)
        return jax.vmap(observations_from_vision)(per.replace(lines=lines))

    after, kept = dropped(per, True), dropped(per, False)
    for a, b in zip(jax.tree.leaves(kept), jax.tree.leaves(before), strict=True):
        np.testing.assert_array_equal(a, b)  # lost: nothing dropped
    truth = jax.tree.map(np.asarray, frames.truth)
    arcs = 0
    for b in range(len(posed)):
        d_hat, b_hat = (np.asarray(a) for a in line_range_bearing(
            poses[b], feats.line_a, feats.line_b))

        arcs += sum(_off_field(before, b, s, d_hat, b_hat)
                    for s in np.flatnonzero(before.line_valid[b]))
        assert not any(_off_field(after, b, s, d_hat, b_hat)
                       for s in np.flatnonzero(after.line_valid[b])), b
        assert after.line_valid[b].any(), b  # the halfway line or another stays
        for s in np.flatnonzero(after.corner_valid[b]):
            xy = after.corner_dist[b, s] * np.array([np.cos(after.corner_bearing[b, s]),
                                                     np.sin(after.corner_bearing[b, s])])
            assert np.linalg.norm(truth.corners[b] - xy, axis=1).min() <= 0.15, b
    assert arcs >= 3, arcs  # the arcs were there to drop
