"""Closed-loop scenarios with every stage real (rendered camera, vision, localization,
belief, decision, motion controller, C MuJoCo physics), at CI sizes. The full-size runs
(32 to 1,024 worlds, 60 s) are in eval/eval_scenarios.py and eval/RESULTS.md."""

import os
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax.config import ConfigError
from aibojax.motion.controller import SKILL, WALK
from aibojax.sim import closed_loop as loop
from aibojax.sim import scenarios as sc

SLOW = pytest.mark.skipif(not os.environ.get("AIBOJAX_SLOW_TESTS"),
                          reason="32 worlds x 20 s of the closed loop: about 10 min of CPU; "
                                 "AIBOJAX_SLOW_TESTS=1 runs it")


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="name"):
        sc.ScenarioConfig(name="penalty")
    with pytest.raises(ConfigError, match="shot_speed"):
        sc.ScenarioConfig(shot_speed=(2.0, 1.0))


def test_placements_depend_on_the_world_not_the_batch():
    a = sc.placements(sc.ScenarioConfig(worlds=3, seed=5))
    b = sc.placements(sc.ScenarioConfig(worlds=6, seed=5))
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y[:3])


def test_behind_ball_start_faces_the_goal():
    robots, balls, _, _ = sc.placements(sc.ScenarioConfig(worlds=5, start="behind_ball"))
    to_ball = balls - robots[:, :2]
    np.testing.assert_allclose(np.linalg.norm(to_ball, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose(np.arctan2(to_ball[:, 1], to_ball[:, 0]), robots[:, 2],
                               atol=1e-6)


def test_closed_loop_with_every_stage_real():
    """Four worlds of the striker start, 4 s, PLPDL from the placement (a kick-off): the
    loop runs end to end on rendered frames, vision finds the ball whenever it is in
    view, the robot's own estimate stays near the truth, and robots walk behind the ball
    and kick it (two of these four within 2.7 s when measured). Scoring: the slow test
    below and eval/RESULTS.md, closed-loop striker."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=4, seconds=4.0,
                            physics="mujoco", localization="plpdl", known_start=True)
    trace = sc.run(cfg, progress=False)
    result = sc.summarize(cfg, trace)
    print(result)
    for leaf in (trace.pose, trace.estimate, trace.ball):
        assert np.isfinite(np.asarray(leaf)).all()
    assert result["ball_visible_frames"] > 20
    assert result["ball_recall"] > 0.8, result
    assert result["loc_error_m_median"] < 0.5, result
    assert (np.asarray(trace.kick) >= 0).any(axis=1).sum() >= 1, "a robot kicks"


def test_striker_kicks_the_ball_at_the_goal_and_scores():
    """The true-pose oracle (the decision and motion on their own), four worlds of the
    striker start, 20 s (the closed-loop target's time): every robot walks behind the ball
    and kicks it at least 1 m toward the goal, walks after it and kicks again, and at least
    two score.
    Measured on the calibrated leg odometry and the outer wall (2026-12-16 20:20): goals at
    7.7, 12.3 and 16.8 s, the fourth world none (on the raw legs: 6.3, 9.5, 16.6 and
    17.7 s); with the striker fixes of eval/RESULTS.md, "Striker on the calibrated
    odometry", goals at 6.2 and 18.4 s (the approach is chaotic: its trajectories part
    within 0.5 s of any change)."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=4, seconds=20.0,
                            physics="mujoco", localization="oracle", stop_scored=True)
    trace = sc.run(cfg, progress=False)
    result = sc.summarize(cfg, trace)
    print(result)
    ball = np.asarray(trace.ball)
    assert (ball[:, :, 0].max(axis=1) - ball[:, 0, 0] >= 1.0).all(), ball[:, -1]
    assert result["success"] >= 2, result


@SLOW
def test_striker_scores_in_80_percent_of_32_worlds():
    """The issue's target: a robot started 1 m behind the ball facing the goal scores
    within 20 s in >= 80% of 32 worlds, every stage real, PLPDL from the placement.
    Measured 2026-12-17 with the ball on its silhouette cone's axis (eval/RESULTS.md,
    "Striker: the first kick's heading"): 27 of 32 (seed 1: 25 of 32; 26 and 28, 27
    and 27, 27 and 25 on the code before main's latest vision, localization and tick
    changes)."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=32, seconds=20.0,
                            physics="mujoco", localization="plpdl", known_start=True,
                            stop_scored=True, batch=4)
    result = sc.summarize(cfg, sc.run(cfg, progress=False))
    print(result)
    assert result["success_rate"] >= 0.8, result


def test_striker_takes_the_ball_and_holds_it_unseen():
    """The dribbling striker (``play="dribble"``): four worlds of the striker start (1 m
    behind the ball, facing the goal), 8 s, on
    rendered frames with the true pose for localization: the robots walk to the ball and
    take it under the chin, and hold it while the camera mostly does not see it (the chin
    sensor keeps the held ball in the belief). Scoring within 20 s is not met yet
    (eval/RESULTS.md, closed loop: the holding walk is too slow)."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=4, seconds=8.0,
                            physics="mujoco", localization="oracle", play="dribble")
    trace = sc.run(cfg, progress=False)
    held, seen = np.asarray(trace.holding), np.asarray(trace.ball_seen)
    print(sc.summarize(cfg, trace), held.mean(axis=1))
    assert held.any(axis=1).sum() >= 3, "the robots take the ball"
    assert (held & ~seen).sum() > 0.5 * held.sum(), "the held ball is mostly out of view"
    assert held.sum() > 0.1 * held.size


def test_the_outer_wall_stops_the_torso():
    """A torso past the carpet's outer wall (carpet 6 x 4 m) stays ``WALL_CLEARANCE``
    inside it, with its velocity into the wall stopped and along it kept; on NumPy
    (the C MuJoCo path) and JAX arrays alike."""
    xy = np.array([[3.4, 0.5], [0.2, -2.3], [1.0, 1.0], [-3.1, 2.1]])
    vxy = np.array([[0.3, 0.1], [0.1, -0.2], [0.5, 0.5], [-0.2, 0.4]])
    lim = (3.0 - sc.WALL_CLEARANCE, 2.0 - sc.WALL_CLEARANCE)
    want_xy = [[lim[0], 0.5], [0.2, -lim[1]], [1.0, 1.0], [-lim[0], lim[1]]]
    want_v = [[0.0, 0.1], [0.1, 0.0], [0.5, 0.5], [0.0, 0.0]]
    for array in (np.asarray, jnp.asarray):
        got_xy, got_v = sc._at_walls(array(xy), array(vxy))
        np.testing.assert_allclose(np.asarray(got_xy), want_xy, atol=1e-6)
        np.testing.assert_allclose(np.asarray(got_v), want_v, atol=1e-6)


def test_leg_odometry_reads_no_motion_while_a_skill_plays():
    """Over one motion frame in which the legs move, a walking robot's leg odometry reads
    the legs' motion (``leg_increments``, composed onto the frame's total so far); a
    robot whose controller plays a skill (a kick) reads none, its total unchanged: the
    legs' stance model read each kick as a turn of about 50 degrees."""
    world = sc.make_world(sc.ScenarioConfig(name="striker", worlds=1, physics="mujoco"))
    robot = world.robots[0]
    qpos = np.asarray(world.scene.stand_qpos, np.float32)
    xmat = np.tile(np.eye(3, dtype=np.float32).reshape(1, 9), (world.scene.model.nbody, 1))
    moved = qpos.copy()
    moved[np.asarray(robot.leg_qpos)] += np.tile([0.0, 0.08, -0.05], 4).astype(np.float32)
    before = types.SimpleNamespace(qpos=jnp.asarray(qpos), xmat=jnp.asarray(xmat))
    after = types.SimpleNamespace(qpos=jnp.asarray(moved), xmat=jnp.asarray(xmat))
    step = np.asarray(loop.leg_increments(world, before, after))
    assert np.abs(step).max() > 1e-3, step
    total = jnp.array([[0.05, 0.0, 0.1]])
    motion = jax.tree.map(lambda x: jnp.stack([x]), world.motion.init())
    walking = loop.legs_moved(world, total, before, after, motion.replace(mode=jnp.full(1, WALK)))
    np.testing.assert_allclose(walking, loop.compose_motion(total, step), atol=1e-7)
    kicking = loop.legs_moved(world, total, before, after,
                              motion.replace(mode=jnp.full(1, SKILL)))
    np.testing.assert_allclose(kicking, total, atol=0)
