"""PLPDL and the field's symmetry: lines and corners alone never flip the belief to the
mirror-image pose, and a coloured goal post flips a mirrored belief back; a goal's two
posts, which look alike, do not spread a sure belief, and one beacon a frame narrows a
spread one.

The field looks the same from (x, y, theta) and from (-x, -y, theta + pi) as far as its
lines and corners go. One compiled batched step serves every test.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.agent import AgentConfig
from aibojax.field import beacon_positions
from aibojax.localization import LocalizationParams, SensorSim, make_localizer, plpdl
from aibojax.localization import scenario as sc
from aibojax.localization.observation import (
    empty_percepts,
    line_range_bearing,
    log_likelihood,
    pose_hypotheses,
    range_bearing,
    simulate_percepts,
)
from aibojax.localization.plpdl import mirror_pose
from aibojax.localization.pwl import wrap_angle

BATCH = 4
STEPS = 60  # 6 s at 10 Hz
YELLOW = 4  # landmark kind of the yellow goal's posts


@functools.cache
def _compiled():
    loc = make_localizer("plpdl", 24)

    def step(state, odo, seen, key):
        k_m, k_s = jax.random.split(key)
        state = loc.sensor_update(loc.motion_update(state, odo, k_m), seen, k_s)
        return state, loc.estimate(state)[0]

    init = jax.jit(jax.vmap(lambda pose: loc.init(None, LocalizationParams(), pose)))
    return loc, init, jax.jit(jax.vmap(step))


def _keys(t):
    return jax.random.split(jax.random.fold_in(jax.random.key(5), t), BATCH)


def _errors(est, truth):
    """Distance (m) of the estimates (B, 2+) to the true positions and to their mirrors."""
    est, truth = np.asarray(est), np.asarray(truth)
    to_truth = np.hypot(*(est[:, :2] - truth[:, :2]).T)
    to_mirror = np.hypot(*(est[:, :2] + truth[:, :2]).T)
    return to_truth, to_mirror


def test_lines_and_corners_alone_keep_the_side():
    """Standing at a point of the five-point path, panning the head, with only lines and
    corners in view after a correct fix: every estimate stays within 0.5 m of the truth
    and nearer it than its mirror image. (Walking, lines and corners alone do not hold
    PLPDL's independent densities within 0.5 m: with odometry only, it drifts off
    without flipping sides.)"""
    loc, init, step = _compiled()
    start = jnp.array([-1.8, -1.0, 0.0])
    standing = sc.Motion(speed=0.0, turn_rate=0.0)

    def one(k):
        run = sc.simulate_run(k, start, jnp.array(sc.FIVE_POINTS), STEPS, loc.features,
                              standing)
        # the beacons and goals are never seen: only the symmetric features are left
        return run.replace(percepts=run.percepts.replace(
            lm_valid=jnp.zeros_like(run.percepts.lm_valid)))

    runs = jax.jit(jax.vmap(one))(jax.random.split(jax.random.key(2), BATCH))
    seen = np.asarray(runs.percepts.line_valid).any(-1) | np.asarray(
        runs.percepts.corner_valid).any(-1)
    assert seen.mean() > 0.5, seen.mean()  # most frames do see lines or corners
    state = init(jnp.broadcast_to(start, (BATCH, 3)))
    worst = 0.0
    for t in range(STEPS):
        state, est = step(state, runs.odometry[:, t],
                          jax.tree.map(lambda a, t=t: a[:, t], runs.percepts), _keys(t))
        to_truth, to_mirror = _errors(est, runs.poses[:, t])
        assert np.all(to_truth < to_mirror), (t, to_truth, to_mirror)
        worst = max(worst, float(to_truth.max()))
    assert worst < 0.5, worst


def test_a_yellow_goal_post_resolves_a_mirrored_belief():
    """A confident belief at the mirror image of the truth is moved to the true side by
    one frame in which the yellow goal is seen (with nothing else wrong): four poses,
    each with four draws of the percept noise. Every estimate lands nearer the truth
    than the mirror and over 1.2 m from the mirror; the typical one within 0.25 m (one
    noisy frame against a confident prior leaves single estimates up to ~0.75 m off)."""
    loc, init, step = _compiled()
    # facing the yellow goal (at -x) from a few metres, in four places
    truth = jnp.array([[-1.2, 0.3, np.pi], [-1.5, -0.4, 3.0], [-0.8, 0.6, -3.0],
                       [-1.0, -0.2, np.pi - 0.2]])
    clean = SensorSim(p_miss=0.0, p_false=0.0)
    to_truth, to_mirror = [], []
    for draw in range(4):
        seen = jax.vmap(lambda k, p: simulate_percepts(k, p, jnp.float32(0.0), loc.features,
                                                       clean))(_keys(100 + draw), truth)
        yellow = np.asarray(seen.lm_valid & (seen.lm_kind == YELLOW)).any(-1)
        assert yellow.all(), seen
        _, est = step(init(mirror_pose(truth)), jnp.zeros((BATCH, 3)), seen, _keys(draw))
        errors = _errors(est, truth)
        to_truth.append(errors[0])
        to_mirror.append(errors[1])
    to_truth, to_mirror = np.concatenate(to_truth), np.concatenate(to_mirror)
    assert np.all(to_truth < to_mirror), (to_truth, to_mirror)
    assert np.all(to_mirror > 1.2), to_mirror
    assert np.median(to_truth) < 0.25, to_truth
    assert np.all(to_truth < 0.8), to_truth


SKY_BLUE = 5  # landmark kind of the sky-blue goal's posts (at +x)


def _misread_corner_frames(truth: np.ndarray, frames: int) -> list:
    """Percepts built by hand at each pose of ``truth`` (B, 3), standing still: the goal
    line x = 2.7 and the two T junctions of the goal area's lines with it, each misread
    as an L whose bisector points 45 degrees off the T's stem (a misreading seen in the
    closed loop); in the last frame the sky-blue post at y = +-0.4 as well. Distances
    and bearings are exact (``range_bearing``, ``line_range_bearing``)."""
    loc = _compiled()[0]
    f = loc.features
    frames_out = []
    for t in range(frames):
        seen = []
        for pose in jnp.asarray(truth):
            side = jnp.sign(pose[1])
            d_line, b_line = line_range_bearing(pose, f.line_a[1:2], f.line_b[1:2])
            d_c, b_c = range_bearing(pose, jnp.array([[2.7, 0.65], [2.7, -0.65]]) * side)
            post = jnp.array([[2.7, 0.4 * side]])
            d_p, b_p = range_bearing(pose, post)
            p = empty_percepts()
            seen.append(p.replace(
                line_dist=p.line_dist.at[0].set(d_line[0]),
                line_bearing=p.line_bearing.at[0].set(b_line[0]),
                line_valid=p.line_valid.at[0].set(True),
                corner_kind=jnp.zeros(2, jnp.int32), corner_dist=d_c, corner_bearing=b_c,
                corner_orient=jnp.full(2, wrap_angle(np.pi - pose[2] - np.pi / 4)),
                corner_valid=jnp.ones(2, bool),
                lm_kind=p.lm_kind.at[0].set(SKY_BLUE), lm_dist=p.lm_dist.at[0].set(d_p[0]),
                lm_bearing=p.lm_bearing.at[0].set(b_p[0]),
                lm_valid=p.lm_valid.at[0].set(t == frames - 1)))
        frames_out.append(jax.tree.map(lambda *a: jnp.stack(a), *seen))
    return frames_out


def test_a_misread_corner_and_a_goal_post_do_not_move_a_right_belief():
    """A belief at the truth, in front of the sky-blue goal, sees two misread corners for
    nine frames (the percepts are unlikely at the truth: the kidnap counter climbs) and
    then the sky-blue post too, which fits the truth and none of the misread corners'
    matches (poses all around the field). In the closed loop the old update
    reseeded from those matches (jumps of 4-5 m, eval/RESULTS.md). Here every estimate
    stays within 0.3 m of the truth in every frame."""
    loc, init, step = _compiled()
    truth = np.array([[1.9, -0.75, 0.5], [1.9, 0.75, -0.5], [1.6, -0.5, 0.2],
                      [1.6, 0.5, -0.2]], np.float32)
    frames = _misread_corner_frames(truth, 10)
    prm = LocalizationParams()
    # the setup is what it claims: the misread frames are unlikely at the truth (mean
    # likelihood of the 3 percepts), and the last frame's corner matches include full
    # poses far from it
    ll = jax.vmap(log_likelihood, in_axes=(0, 0, None, None))(jnp.asarray(truth), frames[0],
                                                             loc.features, prm)
    assert np.all(np.exp(np.asarray(ll) / 3) < prm.srl_threshold), ll
    hyp = pose_hypotheses(jax.tree.map(lambda a: a[0], frames[-1]), loc.features, prm)
    far = np.hypot(*(np.asarray(hyp.pose)[:, :2] - truth[0, :2]).T) > 1.5
    assert np.any(far & (np.asarray(hyp.weight) > 0.5)), hyp
    state = init(jnp.asarray(truth))
    for t, seen in enumerate(frames):
        state, est = step(state, jnp.zeros((BATCH, 3)), seen, _keys(200 + t))
        to_truth, _ = _errors(est, truth)
        assert np.all(to_truth < 0.3), (t, to_truth)


def test_two_far_goal_posts_keep_a_placed_robot_sure_of_its_pose():
    """Robots placed for a kick-off (four places 1.0 to 3.0 m before the sky-blue goal,
    facing it) know where they stand and see both its posts, exactly, for 2 s, standing
    still. Which post is which the colour does not say, and from there the pair fixes
    the heading and the position across only to 0.6 rad and 1.9 m (std): mixed in at
    full share, those values took the spread from 0.1 m to 1.9 m within four frames,
    and in a 4v4 match the robots counted themselves lost in 74% of their frames. Here
    the spread stays under the robot's lost threshold (``AgentConfig.lost_spread``,
    0.5 m) and the estimate within 0.15 m in every frame."""
    loc, init, step = _compiled()
    estimate = jax.jit(jax.vmap(loc.estimate))
    truth = jnp.array([[-0.3, 0.0, 0.0], [-1.2, -0.6, 0.0], [-1.5, 0.5, 0.0],
                       [-0.8, 0.0, 0.1]])
    posts = jnp.array([[2.7, -0.4], [2.7, 0.4]])
    dist, bearing = jax.vmap(lambda p: range_bearing(p, posts))(truth)
    p = empty_percepts()
    seen = jax.vmap(lambda d, b: p.replace(
        lm_kind=p.lm_kind.at[:2].set(SKY_BLUE), lm_dist=p.lm_dist.at[:2].set(d),
        lm_bearing=p.lm_bearing.at[:2].set(b), lm_valid=p.lm_valid.at[:2].set(True)))(
            dist, bearing)
    state = init(truth)
    for t in range(STEPS):
        state, est = step(state, jnp.zeros((BATCH, 3)), seen, _keys(300 + t))
        spread = np.asarray(estimate(state)[1])
        assert np.all(spread[:, :2].max(1) < AgentConfig().lost_spread), (t, spread)
        assert np.all(_errors(est, truth)[0] < 0.15), (t, est)


def test_one_beacon_a_frame_narrows_a_spread_belief():
    """A belief 0.6 m and 0.6 rad wide (std; past the robot's lost threshold), centred
    0.28 m and 0.1 rad off the truth, sees one beacon a frame, exactly (two beacons in
    turn, 0.5 s each), standing still, in four places. One beacon gives no full pose;
    it gives the heading from the position and the position from the heading. When
    the heading needed a position spread under 0.5 m and the position a heading spread
    under 0.25 rad, neither came and the belief stayed 0.6 wide for 3 s (a robot in a
    4v4 match stayed lost so for seconds with its estimate right). Within 2 s here the
    spread is under the lost threshold and the estimate within 0.2 m."""
    loc, _, step = _compiled()
    estimate = jax.jit(jax.vmap(loc.estimate))
    truth = jnp.array([[0.5, 0.6, 0.3], [-1.0, 0.2, 2.0], [1.2, -0.5, -1.0],
                       [-0.4, -0.8, -2.5]])
    start = truth + jnp.array([0.2, -0.2, 0.1])
    state = jax.vmap(lambda p: plpdl.init(None, LocalizationParams(), p, sigma=0.6,
                                          cfg=plpdl.PLPDLConfig(24),
                                          features=loc.features))(start)
    assert np.all(np.asarray(estimate(state)[1]) > 0.55)
    beacons = beacon_positions()
    p = empty_percepts()
    for t in range(STEPS):
        k = (1, 3)[(t // 15) % 2]
        dist, bearing = jax.vmap(lambda q, k=k: range_bearing(q, beacons[k]))(truth)
        seen = jax.vmap(lambda d, b, k=k: p.replace(
            lm_kind=p.lm_kind.at[0].set(k), lm_dist=p.lm_dist.at[0].set(d),
            lm_bearing=p.lm_bearing.at[0].set(b), lm_valid=p.lm_valid.at[0].set(True)))(
                dist, bearing)
        state, est = step(state, jnp.zeros((BATCH, 3)), seen, _keys(400 + t))
    spread = np.asarray(estimate(state)[1])
    assert np.all(spread[:, :2].max(1) < AgentConfig().lost_spread), spread
    assert np.all(_errors(est, truth)[0] < 0.2), est


def test_a_kidnapped_confident_belief_reseeds_within_a_few_frames():
    """A confident belief (0.1 m) 3 m from the truth, the robot seeing from the truth
    what is there to see (facing a goal, clean percepts): the landmarks contradict the
    belief, which reseeds and is within 0.3 m of the truth after 10 frames (1 s), in
    each of four places."""
    loc, init, step = _compiled()
    truth = jnp.array([[-1.2, 0.3, np.pi], [1.5, -0.4, 0.1], [-0.5, 0.8, 3.0],
                       [1.0, -0.6, -0.2]])
    # the belief 3 m away, heading kept
    believed = truth + jnp.array([[3.0, 0.0, 0.0], [-3.0, 0.0, 0.0], [1.8, -2.4, 0.0],
                                  [-2.4, 1.8, 0.0]])
    clean = SensorSim(p_miss=0.0, p_false=0.0)
    state = init(believed)
    for t in range(10):
        seen = jax.vmap(lambda k, p: simulate_percepts(k, p, jnp.float32(0.0), loc.features,
                                                       clean))(_keys(200 + t), truth)
        state, est = step(state, jnp.zeros((BATCH, 3)), seen, _keys(t))
    err = np.hypot(*(np.asarray(est)[:, :2] - np.asarray(truth)[:, :2]).T)
    assert np.all(err < 0.3), err


def test_fused_takes_only_values_consistent_with_the_cluster():
    """A value within ``FUSE_GATE`` std of the main cluster is fused with it (the
    Gaussian product, closed form); one beyond it contradicts the cluster and is left as
    it is, so it can neither narrow the belief nor be pulled into it."""
    mean, spread = jnp.float32(1.0), jnp.float32(0.1)
    centers, sigmas = jnp.array([1.1, 2.5]), jnp.array([0.2, 0.2])
    fc, fs = plpdl._fused(centers, sigmas, mean, spread)
    var = 0.1 ** 2 + 0.2 ** 2
    np.testing.assert_allclose(fc[0], (1.0 * 0.2 ** 2 + 1.1 * 0.1 ** 2) / var, rtol=1e-6)
    np.testing.assert_allclose(fs[0], 0.1 * 0.2 / np.sqrt(var), rtol=1e-6)
    assert abs(2.5 - 1.0) > plpdl.FUSE_GATE * np.sqrt(var)
    np.testing.assert_allclose([fc[1], fs[1]], [2.5, 0.2], rtol=1e-6)


def test_one_field_line_corrects_a_drifted_heading():
    """A belief at the true position whose heading drifted 0.25 rad (14 degrees; leg
    odometry misses turns), 0.1 rad wide, sees one field line a frame and nothing else,
    exactly, standing still, in four places. Every field line is axis-aligned, so the
    line's bearing gives the heading up to a quarter turn: the implied value is the axis
    direction nearest the estimate's foot direction less the bearing (closed form), and
    within 2 s the heading is within 0.05 rad of the truth, the position within 0.15 m."""
    loc, _, step = _compiled()
    f = loc.features
    truth = jnp.array([[1.5, 0.3, 0.1], [-1.0, -0.6, 2.9], [0.4, 0.9, 1.4],
                       [-0.8, -1.2, -1.7]])
    lines = [1, 0, 2, 3]  # the goal lines at x = +-2.7, the side lines at y = +-1.8
    start = truth + jnp.array([0.0, 0.0, 0.25])
    state = jax.vmap(lambda p: plpdl.init(None, LocalizationParams(), p, sigma=0.1,
                                          cfg=plpdl.PLPDLConfig(24), features=f))(start)
    p = empty_percepts()
    seen = []
    for q, i in zip(truth, lines, strict=True):
        d, b = line_range_bearing(q, f.line_a[i:i + 1], f.line_b[i:i + 1])
        seen.append(p.replace(line_dist=p.line_dist.at[0].set(d[0]),
                              line_bearing=p.line_bearing.at[0].set(b[0]),
                              line_valid=p.line_valid.at[0].set(True)))
    seen = jax.tree.map(lambda *a: jnp.stack(a), *seen)
    # the implied heading against the closed form, from the drifted belief
    for w in range(BATCH):
        one = jax.tree.map(lambda a, w=w: a[w], seen)
        ts = plpdl._implied_values(jax.tree.map(lambda a, w=w: a[w], state), one, f,
                                   jnp.asarray(False))[2]
        b = float(one.line_bearing[0])
        quarter = np.pi / 2
        want = np.round((float(start[w, 2]) + b) / quarter) * quarter - b
        got = np.asarray(ts[0])[-3]  # the line slots come last, the seen one first
        assert abs(wrap_angle(jnp.float32(got - want))) < 1e-5, (w, got, want)
        assert abs(wrap_angle(jnp.float32(got - truth[w, 2]))) < 1e-5, (w, got)
    for t in range(20):
        state, est = step(state, jnp.zeros((BATCH, 3)), seen, _keys(500 + t))
    err = np.abs(np.asarray(wrap_angle(est[:, 2] - truth[:, 2])))
    assert np.all(err < 0.05), err
    assert np.all(_errors(est, truth)[0] < 0.15), est
