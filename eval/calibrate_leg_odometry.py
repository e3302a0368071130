"""Calibrate the leg odometry against C MuJoCo's true body motion.

    python eval/calibrate_leg_odometry.py [--out out/leg_odometry] [key=value ...]

Runs a closed-loop scenario (``configs/leg_odometry.yaml``: the five-point path in C
MuJoCo, 8 worlds x 20 s, seed 1, so that the localize scenario's seed 0 stays out of the
fit) with the raw leg odometry (``odometry=legs_raw``, no added noise), then fits, for
each lag of a grid, the lagged leg motion (``aibojax.agent.sensors.lagged_motion``) to
the torso's true motion over each camera frame by least squares per component (dx, dy,
dtheta). Prints, per lag, the
gains and the odometry's error summed over 1 s windows (rms, against the truth), and
writes them to ``<out>/calibration.json``. The lag with the smallest heading error and
its gains are ``LEG_ODOMETRY_LAG`` and ``LEG_ODOMETRY_GAIN`` in
``aibojax/agent/sensors.py`` (Impossibles 2007 report, section 5.4: localization's
movement update takes the motion as the robot measures it).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

from aibojax.agent.sensors import calibrated_leg_odometry, lagged_motion
from aibojax.cli import JobSpec, run_job
from aibojax.config import ConfigError, dump_config
from aibojax.io.common import atomic_write_text
from aibojax.sim import scenarios as sc

LAGS = (0.0, 0.032, 0.048, 0.064, 0.08, 0.096, 0.128)  # s
WINDOW = 1.0  # s


def window_rms(est: np.ndarray, true: np.ndarray, frames: int) -> np.ndarray:
    """(3,) rms over worlds and windows of the error summed over ``frames`` frames."""
    w, t = true.shape[:2]
    k = t // frames * frames
    diff = (est[:, :k] - true[:, :k]).reshape(w, -1, frames, 3).sum(2)
    return np.sqrt((diff ** 2).mean((0, 1)))


def fit(raw: np.ndarray, true: np.ndarray, dt: float) -> list[dict]:
    """Per lag of ``LAGS``: least-squares gains (3,) and the 1 s window errors."""
    rows = []
    frames = int(round(WINDOW / dt))
    for lag in LAGS:
        lagged = np.zeros_like(raw)
        state = np.zeros_like(raw[:, 0])
        for k in range(raw.shape[1]):
            state = np.asarray(lagged_motion(state, raw[:, k], dt, lag))
            lagged[:, k] = state
        gain = (lagged * true).sum((0, 1)) / (lagged * lagged).sum((0, 1))
        est = np.asarray(calibrated_leg_odometry(lagged, gain))
        rows.append({"lag_s": lag, "gain": gain.tolist(),
                     "window_rms": window_rms(est, true, frames).tolist()})
    return rows


SPEC = JobSpec(name="calibrate-leg-odometry", description=__doc__, config=sc.ScenarioConfig,
               default_config="configs/leg_odometry.yaml", default_out="out/leg_odometry")


def run(cfg: sc.ScenarioConfig, args) -> int:
    if cfg.odometry != "legs_raw":
        raise ConfigError("the calibration is fit on the raw leg odometry", "odometry",
                          cfg.odometry)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    world = dataclasses.replace(sc.make_world(cfg), odometry_noise=0.0)
    trace = sc.run(cfg, world, progress=not args.no_progress)
    # The first two readings measured no motion of the trace (``true_odometry``).
    raw, true = np.asarray(trace.odometry, np.float64)[:, 2:], sc.true_odometry(trace)[:, 2:]
    rows = fit(raw, true, sc.frame_period())
    print(f"{'lag s':>6} | {'gain dx':>7} {'dy':>6} {'dtheta':>6} | "
          f"{WINDOW:.0f} s window rms: dx m, dy m, dtheta rad")
    for r in rows:
        g, e = r["gain"], r["window_rms"]
        print(f"{r['lag_s']:6.3f} | {g[0]:7.3f} {g[1]:6.3f} {g[2]:6.3f} | "
              f"{e[0]:.3f} {e[1]:.3f} {e[2]:.3f}")
    best = min(rows, key=lambda r: r["window_rms"][2])
    print(f"best: lag {best['lag_s']} s, gain {np.round(best['gain'], 2).tolist()}")
    atomic_write_text(out / "calibration.json",
                      json.dumps({"fits": rows, "best": best}, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    return run_job(SPEC, run, argv)


if __name__ == "__main__":
    sys.exit(main())
