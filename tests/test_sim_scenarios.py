"""Closed-loop scenarios with every stage real (rendered camera, vision, localization,
belief, decision, motion controller, C MuJoCo physics), at CI sizes. The full-size runs
(32 to 1,024 worlds, 60 s) are in eval/eval_scenarios.py and eval/RESULTS.md."""

import os

import numpy as np
import pytest

from aibojax.config import ConfigError
from aibojax.sim import scenarios as sc

SLOW = pytest.mark.skipif(not os.environ.get("AIBOJAX_SLOW_TESTS"),
                          reason="32 worlds x 20 s of the closed loop: about N min of CPU; "
                                 "AIBOJAX_SLOW_TESTS=1 runs it")
# Measured: PLPDL, 4 worlds x 12 s: see eval/RESULTS.md (closed-loop striker).
SCORED_OF_4 = 2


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


def test_striker_scores_with_every_stage_real():
    """Four worlds of the striker start (1 m behind the ball, facing the goal), up to 12 s,
    PLPDL from the placement (a kick-off): the loop runs end to end on rendered frames,
    vision finds the ball whenever it is in view, the robot's own estimate stays near the
    truth, and it walks behind the ball and kicks it into the goal. CI size; the issue's
    target (>= 80% of 32 worlds within 20 s) is the slow test below."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=4, seconds=12.0,
                            physics="mujoco", localization="plpdl", known_start=True,
                            stop_scored=True)
    trace = sc.run(cfg, progress=False)
    result = sc.summarize(cfg, trace)
    print(result)
    for leaf in (trace.pose, trace.estimate, trace.ball):
        assert np.isfinite(np.asarray(leaf)).all()
    assert result["ball_visible_frames"] > 20
    assert result["ball_recall"] > 0.8, result
    assert result["loc_error_m_median"] < 0.5, result
    assert result["kicks"] >= 4, result
    assert result["success"] >= SCORED_OF_4, result


@SLOW
def test_striker_scores_in_80_percent_of_32_worlds():
    """The issue's target: a robot started 1 m behind the ball facing the goal scores
    within 20 s in >= 80% of 32 worlds, every stage real, PLPDL from the placement."""
    cfg = sc.ScenarioConfig(name="striker", start="behind_ball", worlds=32, seconds=20.0,
                            physics="mujoco", localization="plpdl", known_start=True,
                            stop_scored=True, batch=8)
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
