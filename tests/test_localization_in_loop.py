"""Localization in the closed loop, on the loop's own recorded inputs.

The traces in tests/data were recorded by the closed loop with every stage real
(rendered camera, vision, PLPDL, the waypoint player, the motion controller, C MuJoCo
physics):

    python eval/eval_scenarios.py --methods plpdl --save-traces --no-video \
        name=localize worlds=8 seconds=20 physics=mujoco        (and name=kidnap kidnap_at=8)

(``<name>_plpdl_trace.npz``, kept here as ``loop_<name>_plpdl.npz``), both on the
robot's calibrated leg odometry (``odometry=legs``, the default).

Each holds the truth, the robot's own estimates, and what its odometry and vision gave
localization each frame. Replaying PLPDL on those inputs reproduces the loop's
estimates without rendering or physics (up to float rounding, which the densities'
pruning amplifies now and then: the statistics agree, single frames may not), so the
issue's in-loop targets are checked here at CPU cost on the current PLPDL: the
five-point path's median error and the kidnap recovery.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from aibojax.sim import scenarios as sc

DATA = Path(__file__).parent / "data"


def _config(name: str, trace: sc.Trace) -> sc.ScenarioConfig:
    worlds, frames = trace.pose.shape[:2]
    return sc.ScenarioConfig(name=name, worlds=worlds, seconds=frames * sc.frame_period(),
                             localization="plpdl", kidnap_at=8.0)


@pytest.fixture(scope="module")
def replays():
    out = {}
    for name in ("localize", "kidnap"):
        trace = sc.load_trace(DATA / f"loop_{name}_plpdl.npz")
        cfg = _config(name, trace)
        out[name] = cfg, trace, sc.replay_localization(cfg, trace, "plpdl", 32)
    return out


@pytest.mark.parametrize("name", ["localize", "kidnap"])
def test_replay_reproduces_the_loop(replays, name):
    cfg, trace, est = replays[name]
    close = np.linalg.norm(est[..., :2] - trace.estimate[..., :2], axis=-1) < 0.05
    assert close.mean() > 0.85, f"{close.mean():.3f} of frames within 5 cm of the loop's"
    loop, replay = sc.summarize(cfg, trace), sc.summarize(cfg, trace.replace(estimate=est))
    assert abs(loop["loc_error_m_median"] - replay["loc_error_m_median"]) < 0.02, (loop, replay)


# On the calibrated leg odometry (the lower diagonal pair as stance, lagged and scaled
# against C MuJoCo's true motion, its remaining error in the movement update) with the
# Gaussian-product PLPDL update, the loop re-recorded 2026-12-16 20:05 (the outer wall
# stopping the robot) gave 0.054 / 0.118 m (median / p95); on the raw legs and the mixing
# update, 0.242 / 1.32 m (eval/RESULTS.md, "The five-point path on the calibrated leg
# odometry").
def test_five_point_path_error(replays):
    """The issue's target: median in-loop error on the five-point path <= 0.20 m."""
    cfg, trace, est = replays["localize"]
    result = sc.summarize(cfg, trace.replace(estimate=est))
    print(result)
    assert result["loc_error_m_median"] <= 0.20, result


def test_leg_odometry_follows_the_true_motion(replays):
    """The loop's calibrated leg odometry (``aibojax.agent.sensors``, 10% noise on each
    reading) against C MuJoCo's true torso motion on the five-point path, summed over
    1 s windows: the distance ahead and the turning within 10% of the truth (the raw
    legs read 0.73 and 0.65 of them), the heading within 0.2 rad rms (raw: 0.33 rad)."""
    _, trace, _ = replays["localize"]
    odo, true = np.asarray(trace.odometry, np.float64)[:, 2:], sc.true_odometry(trace)[:, 2:]
    n = round(1.0 / sc.frame_period())
    w, t = true.shape[:2]
    got, want = (x[:, :t // n * n].reshape(w, -1, n, 3).sum(2) for x in (odo, true))
    ahead = got[..., 0].sum() / want[..., 0].sum()
    turn = np.sum(got[..., 2] * np.sign(want[..., 2])) / np.sum(np.abs(want[..., 2]))
    heading = float(np.sqrt(np.mean((got - want)[..., 2] ** 2)))
    print(ahead, turn, heading)
    assert 0.9 <= ahead <= 1.1 and 0.9 <= turn <= 1.1, (ahead, turn)
    assert heading <= 0.2, heading


def test_kidnap_recovery(replays):
    """The issue's target, as it reads: after a kidnap the belief is back within 0.3 m
    within 10 s in >= 80% of worlds, and held for 1 s as well (the scenario's default
    ``recovered_hold``) in >= 60%. The loop re-recorded with the outer wall: 8 of 8 (without
    it two kidnapped robots walked off the carpet, eval/RESULTS.md, "Kidnap: robots that
    walk off the carpet")."""
    cfg, trace, est = replays["kidnap"]
    replayed = trace.replace(estimate=est)
    back = sc.summarize(dataclasses.replace(cfg, recovered_hold=0.0), replayed)
    held = sc.summarize(cfg, replayed)
    print(back, held)
    assert back["success_rate"] >= 0.8, back
    assert held["success_rate"] >= 0.6, held
