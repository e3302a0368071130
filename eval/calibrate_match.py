"""Measure in physics what the abstract match engine assumes; write its calibration table.

    python eval/calibrate_match.py [--out assets/match_calibration.json] [--worlds 16]

Walk limits are the speeds the motion controller reaches at full command along each axis
with the walk table (``assets/walk_table.json``); the table's own best per-axis speeds
(``match.robots.walk_limits``) are kept in ``source`` for comparison. The turn rate,
the walk's start-up from standing, its heading noise and its response to the match
players' approach (speed and yaw rate by commanded turn), kicks, get-up times, ball
deceleration and the time-to-ball reference are measured here through the motion
controller and C MuJoCo (``aibojax.match.calibrate``). A kick's
launch speed in the table is the speed that rolls the abstract ball (constant
deceleration) as far as the physics ball went, v = sqrt(2 a d) per trial, so that the
abstract engine reproduces the distance; the peak speed the physics ball reached is
kept alongside for reference. Prints a summary; writes the table atomically
(``aibojax.match.calibration``).
"""

from __future__ import annotations

import argparse
import datetime
import sys

import numpy as np
from tqdm import tqdm

from aibojax.match import calibrate as mc
from aibojax.match import calibration as cal
from aibojax.match import robots as rb
from aibojax.match.config import RobotConfig
from aibojax.motion import skills as sk
from aibojax.motion.omni import DEFAULT_WALK_TABLE

ROLL_SPEEDS = np.array([0.5, 1.0, 1.5, 2.0])  # m/s
# Bins of the commanded |turn| fraction for the approach response: straight, gentle,
# moderate and sharp corrections, and the full turn a robot facing away starts with.
APPROACH_BINS = np.array([0.0, 0.05, 0.15, 0.3, 0.6, 0.99, 1.0001])
# The held-command grid kept for reference (full speed): ahead, diagonal, sideways, back.
HELD_DIRECTIONS = np.array([0.0, np.pi / 4, np.pi / 2, np.pi])
HELD_TURNS = np.array([0.0, 0.25, 0.5, 1.0])


def measure(worlds: int, seed: int, progress: bool = True) -> dict:
    """Every measurement of the table; keys as ``calibration.save`` takes them."""
    rng = np.random.default_rng(seed)
    bar = tqdm(total=6 + len(sk.KICK_NAMES) + len(cal.FALL_POSES), desc="calibration",
               disable=not progress)
    table_limits = rb.walk_limits(RobotConfig(walk_table=str(DEFAULT_WALK_TABLE)))[:3]
    walked = mc.walk_speeds(rng, worlds)
    fwd, back, side = (float(np.median(walked[k])) for k in ("forward", "backward", "side"))
    bar.update()
    turn = mc.turn_rate(rng, worlds)
    held = mc.walk_response(HELD_DIRECTIONS, np.array([1.0]), HELD_TURNS, rng, worlds)[:, 0]
    bar.update()
    rest = mc.walk_from_rest(rng, worlds)
    tau_walk, _ = mc.startup_time(rest["walk"])
    tau_turn, _ = mc.startup_time(rest["turn"])
    heading = mc.heading_diffusion(rest["yaw"])
    bar.update()
    limits = (fwd, back, side, float(np.median(turn)))
    approach = mc.approach_gain(rng, worlds, limits, APPROACH_BINS)
    bar.update()
    rolled = mc.ball_roll(ROLL_SPEEDS)
    decel_each = ROLL_SPEEDS ** 2 / (2 * rolled)
    decel = float(np.mean(decel_each))
    bar.update()
    kicks = {}
    for k, name in enumerate(sk.KICK_NAMES):
        t = mc.kick_trials(k, rng, worlds)
        launch = np.sqrt(2 * decel * t["travel"])
        kicks[name] = {"speed_mean": float(launch.mean()), "speed_sd": float(launch.std(ddof=1)),
                       "angle_mean": float(np.mean(t["angle"])),
                       "angle_sd": float(np.std(t["angle"], ddof=1)),
                       "travel_mean": float(t["travel"].mean()),
                       "travel_sd": float(t["travel"].std(ddof=1)), "trials": worlds,
                       "peak_speed_mean": float(t["peak_speed"].mean())}
        bar.update()
    getup, getup_rate = {}, {}
    for pose in cal.FALL_POSES:
        times = mc.getup_times(pose, rng, worlds)
        ok = np.isfinite(times)
        getup[pose] = float(np.median(times[ok])) if ok.any() else None
        getup_rate[pose] = float(ok.mean())
        bar.update()
    ttb = mc.time_to_ball(rng, worlds)
    bar.update()
    bar.close()
    return {
        "walk": {"forward_speed": fwd, "backward_speed": back, "side_speed": side,
                 "turn_rate": float(np.median(turn)), "shared_turn_budget": True,
                 "startup_s": {"walk": tau_walk, "turn": tau_turn}, "heading_noise": heading,
                 "approach": {k: approach[k] for k in ("turn", "speed", "yaw")}},
        "ball_decel": decel, "kicks": kicks, "getup_s": getup,
        "time_to_ball": ttb[np.isfinite(ttb)],
        "source": {
            "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
            "tool": "eval/calibrate_match.py", "worlds": worlds, "seed": seed,
            "scene": "one ERS-7 on the field, calibrated ers7 servos, C MuJoCo",
            "controller": "learned_controller (assets/walk_table.json)",
            "walk_table_limits": dict(zip(("forward", "backward", "side"), table_limits,
                                          strict=True)),
            "walk_speed_samples": {k: v.tolist() for k, v in walked.items()},
            "turn_rate_samples": [float(x) for x in turn],
            "walk_held": {"direction": HELD_DIRECTIONS.tolist(), "speed": 1.0,
                          "turn": HELD_TURNS.tolist(),
                          "velocity_vx_vy_yaw_rate": held.tolist()},
            "ball_roll": {"speeds": ROLL_SPEEDS.tolist(), "distances": rolled.tolist(),
                          "decel_each": decel_each.tolist()},
            "getup_success_rate": getup_rate,
            "approach_bins": APPROACH_BINS.tolist(),
            "approach_samples": approach["samples"],
            "walk_from_rest_first_half_second": {
                "walk_m_per_s": float(rest["walk"].mean(0)[62] / 0.5),
                "turn_rad_per_s": float(rest["turn"].mean(0)[62] / 0.5)},
            "time_to_ball_not_reached": int((~np.isfinite(ttb)).sum()),
        },
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=cal.DEFAULT_CALIBRATION)
    ap.add_argument("--worlds", type=int, default=16, help="trials per measurement")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    if args.worlds < 2:
        ap.error(f"--worlds {args.worlds}: need at least 2 trials per measurement")
    m = measure(args.worlds, args.seed, not args.no_progress)
    cal.save(args.out, **m)
    w = m["walk"]
    print(f"walk: forward {w['forward_speed']:.3f} back {w['backward_speed']:.3f} "
          f"side {w['side_speed']:.3f} m/s, turn {w['turn_rate']:.2f} rad/s; "
          f"ball decel {m['ball_decel']:.3f} m/s^2")
    for name, k in m["kicks"].items():
        print(f"kick {name:8s}: travel {k['travel_mean']:.2f} +- {k['travel_sd']:.2f} m, "
              f"angle {np.degrees(k['angle_mean']):+.0f} +- {np.degrees(k['angle_sd']):.0f} "
              f"deg, launch {k['speed_mean']:.2f} m/s (peak {k['peak_speed_mean']:.2f})")
    held = np.asarray(m["source"]["walk_held"]["velocity_vx_vy_yaw_rate"])
    print("held commands at full speed, forward: " + ", ".join(
        f"turn {t:.2f}: {np.hypot(*v[:2]):.2f} m/s {v[2]:.2f} rad/s"
        for t, v in zip(HELD_TURNS, held[0], strict=True)))
    print(f"start-up time constants: walk {w['startup_s']['walk']:.3f} s, turn "
          f"{w['startup_s']['turn']:.3f} s; heading noise {w['heading_noise']:.3f} rad/sqrt(s)")
    a = w["approach"]
    print("approach (|turn|: speed gain, yaw gain): " + ", ".join(
        f"{t:.2f}: {v:.2f}, {y:.2f}" for t, v, y in zip(a["turn"], a["speed"], a["yaw"],
                                                       strict=True)))
    print(f"get-up median s: {m['getup_s']} (success {m['source']['getup_success_rate']})")
    t = m["time_to_ball"]
    print(f"time to ball: median {np.median(t):.2f} s over {len(t)} reached, "
          f"{m['source']['time_to_ball_not_reached']} not within 8 s")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
