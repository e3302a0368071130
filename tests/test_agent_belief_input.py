"""Vision percepts -> the world model's BeliefInput, against a NumPy reference of the
slot layout (report chapter 3, Table 1) on random percepts."""

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.agent.belief_input import HELD_BALL, belief_input
from aibojax.belief import model as wmlib
from aibojax.types import (
    BallPercept,
    LandmarkPercepts,
    LinePercepts,
    ObstaclePercepts,
    VisionPercepts,
)


def _random_percepts(rng: np.random.Generator, obstacles: int = 8) -> VisionPercepts:
    """One frame's percepts at random (a goal sometimes NaN, obstacle distances on a
    0.1 m grid so that some tie)."""
    def xy(*shape):
        return rng.uniform(-3.0, 3.0, (*shape, 2)).astype(np.float32)

    def flags(*shape):
        return rng.random(shape) < 0.5

    goals, posts = xy(2), xy(2, 2)
    glitch = rng.random(2) < 0.2  # a glitch: never seen
    goals[glitch], posts[glitch] = np.nan, np.nan
    left = np.round(xy(obstacles), 1)  # coarse, so that some distances tie
    return VisionPercepts(
        ball=BallPercept(found=flags()[()], position=rng.uniform(-2, 2, 3).astype(np.float32),
                         centre=np.zeros(2, np.float32), radius=np.float32(5.0),
                         range_from_size=np.float32(1.0)),
        landmarks=LandmarkPercepts(goals_found=flags(2), goals=goals, posts=posts,
                                   post_visible=flags(2, 2), beacons_found=flags(4),
                                   beacons=xy(4)),
        obstacles=ObstaclePercepts(valid=flags(obstacles), left=left, right=left,
                                   team=rng.integers(0, 2, obstacles).astype(np.int32)),
        lines=LinePercepts(valid=flags(3), count=np.zeros(3, np.int32),
                           image_ends=np.zeros((3, 2, 2), np.float32),
                           ground_ends=np.zeros((3, 2, 2), np.float32), ground_ok=flags(3),
                           corner_valid=flags(3), corner=xy(3),
                           corner_kind=np.zeros(3, np.int32)),
        labels_converged=np.bool_(True),
    )


def _goal_centre(posts: np.ndarray, whole: np.ndarray, heading: float, width: float = 0.8):
    """(centre, measured): a goal's centre from its whole posts: their midpoint, or half
    the goal's width along the field's y axis from the only whole one, the way along it
    in which the bearing, stepped 1 mm, moves toward the other post (the left post's
    other lies right of it)."""
    if whole[0] and whole[1]:
        return posts.mean(0), True
    if not (whole[0] or whole[1]):
        return posts.mean(0), False
    k = 0 if whole[0] else 1
    if not np.all(np.isfinite(posts[k])):
        return posts[k], True  # a glitch: not finite, so never seen
    line = np.array([np.sin(heading), np.cos(heading)])
    bearing = np.arctan2(posts[k][1], posts[k][0])
    for u in (line, -line):
        c = posts[k] + 1e-3 * u
        turn = (np.arctan2(c[1], c[0]) - bearing + np.pi) % (2 * np.pi) - np.pi
        if (turn < 0) == (k == 0):
            return posts[k] + 0.5 * width * u, True
    raise AssertionError("no side")


def _reference(per: VisionPercepts, team: int, held: bool, heading: float = 0.0):
    """(rel (14, 2), seen (14,)) in float64, the slots filled one by one."""
    rel, seen = np.zeros((wmlib.NUM_SLOTS, 2)), np.zeros(wmlib.NUM_SLOTS, bool)
    rel[wmlib.BALL] = HELD_BALL if held else per.ball.position[:2]
    seen[wmlib.BALL] = per.ball.found or held
    lm = per.landmarks
    goals = [_goal_centre(p, v, heading) for p, v in zip(lm.posts, lm.post_visible,
                                                         strict=True)]
    rel[wmlib.GOALS] = [g[0] for g in goals]
    seen[wmlib.GOALS] = lm.goals_found & np.array([g[1] for g in goals])
    rel[wmlib.BEACONS], seen[wmlib.BEACONS] = lm.beacons, lm.beacons_found
    ob = per.obstacles
    centre = 0.5 * (ob.left + ob.right)
    dist = np.where(ob.valid & (ob.team != team), np.linalg.norm(centre, axis=-1), np.inf)
    order = np.argsort(dist, kind="stable")[:wmlib.NUM_OPPONENTS]
    n = int(np.sum(np.isfinite(dist[order])))
    rel[wmlib.OPPONENTS.start:wmlib.OPPONENTS.start + n] = centre[order[:n]]
    seen[wmlib.OPPONENTS.start:wmlib.OPPONENTS.start + n] = True
    finite = np.all(np.isfinite(rel), axis=-1)
    return np.where(finite[:, None], rel, 0.0), seen & finite


def test_belief_input_slots_match_a_numpy_reference():
    rng = np.random.default_rng(0)
    cases = [(_random_percepts(rng), k % 2, k % 5 == 0) for k in range(24)]
    per = jax.tree.map(lambda *a: jnp.stack(a), *[c[0] for c in cases])
    teams = jnp.asarray([c[1] for c in cases], jnp.int32)
    held = jnp.asarray([c[2] for c in cases])
    heading = 0.7
    pose = jnp.asarray([0.2, -0.1, heading])
    got = jax.jit(jax.vmap(lambda p, t, h: belief_input(p, 1.5, pose, 0.8, t, h)))(
        per, teams, held)
    for b, case in enumerate(cases):
        rel, seen = _reference(*case, heading)
        np.testing.assert_array_equal(np.asarray(got.seen[b]), seen, err_msg=str(b))
        np.testing.assert_allclose(np.asarray(got.rel[b])[seen], rel[seen], atol=1e-6)
        want = 0.9 * (1 - 0.5 * np.clip(np.linalg.norm(rel, axis=-1) / 4.0, 0, 1))
        np.testing.assert_allclose(np.asarray(got.reliability[b])[seen], want[seen], atol=1e-6)
    assert np.any(np.asarray(got.seen)[:, wmlib.OPPONENTS].sum(1) >= 2)


def test_goal_centre_from_one_whole_post_is_half_a_goal_width_along_the_goal():
    """A goal seen in part (one post cut by the image border, its range meaningless) is
    centred half its width from the whole post along the goal line, toward the cut one;
    with no whole post it is not measured."""
    from aibojax.agent.belief_input import goal_centre

    centre = jax.jit(goal_centre)
    # The robot 2 m before the goal's middle, facing it: the goal line is its y axis.
    left, right, cut = np.array([2.0, 0.4]), np.array([2.0, -0.4]), np.array([40.0, 0.5])
    for line in (np.array([0.0, 1.0]), np.array([0.0, -1.0])):
        for posts, whole in [((left, cut), (True, False)), ((cut, right), (False, True)),
                             ((left, right), (True, True))]:
            c, ok = centre(jnp.asarray(np.stack(posts), jnp.float32), jnp.asarray(whole),
                           jnp.asarray(line, jnp.float32))
            np.testing.assert_allclose(np.asarray(c), [2.0, 0.0], atol=1e-6)
            assert bool(ok)
    _, ok = centre(jnp.asarray(np.stack([cut, cut]), jnp.float32), jnp.asarray([False, False]),
                   jnp.asarray([0.0, 1.0]))
    assert not bool(ok)
