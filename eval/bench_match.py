"""Benchmark: full two-half 4v4 matches per minute for batches of parallel matches.

    python eval/bench_match.py --out out/bench/match.json [--sizes 1024,4096,16384,65536]
                               [--ticks 12000] [key=value match-config overrides]
    python eval/bench_match.py --engine physics --out out/bench/match_physics.json
                               [--path mujoco|mjx] [--per-side 4] [--frames 8] [--sizes 1,2]
                               [--localization plpdl] [--profile]
    python eval/bench_match.py --engine physics --against-off 64 --out out/bench/off.json
                               [--path mjx] [--strategy fuzzy_tsd] [--half-seconds 60]

``--engine physics`` times full-physics closed-loop matches (``aibojax.match.physics``:
every robot renders, sees, localizes, decides and walks) over ``--frames`` camera frames
of 32 ms and scales to a full match (2 x 600 s = 37,500 frames), with the abstract engine
at the same batch sizes in the same run for the ratio. ``--path mujoco`` (default) is the
C MuJoCo path (robots' ticks jitted, physics on CPU threads, scene settings
``scene_fast``); ``--path mjx`` is one jitted ``lax.fori_loop`` of the vmapped
``PhysicsMatch.step`` (for GPUs, ``scene_cg``; its compile time is reported apart; the
program takes the frame count as an argument and is timed at 0 frames and at
``--frames``, the difference being the frames' time; ``--profile`` adds each stage of a
frame run alone, each compiled apart: render, vision, tick after vision, comm, referee,
motion, physics and the whole frame, per robot, next to the same stages of the
one-robot closed loop with as many robots in the same run, with XLA's FLOPs and bytes
per robot and the match's time over the loop's). Every batch size is its own
program (one compile each). CPU defaults: 4v4, sizes 1,2, 8 frames; GPU: sizes
1,64,256,1024.

``--against-off N`` plays N full-physics matches (full pipeline: ``--localization``,
default PLPDL) of ``--per-side`` robots running ``--strategy`` against a team whose
robots are all switched off (``MatchParams.robot_off``; the playing team alternates
between team 0 and team 1), two halves of ``--half-seconds``, the robots playing
``match.play`` (default "kick": approach and kick), as one batch of one
program on ``--path`` (``tournament.switched_off_params``), and reports the playing
team's goals for and against per match and its wins, draws and losses with 95%
intervals (``tournament.versus_switched_off``), with the wall time. On a CPU only tiny
sizes are affordable: a 4v4 match took about 0.24 s of wall time a camera frame on a
shared 2-core CPU with oracle localization (about 0.4 s with PLPDL), so one 60 s half
(1,875 frames) is minutes per match.

Each batch is one jitted ``vmap`` of ``MatchSimulator.play`` (one ``lax.scan`` over the
ticks), sharded over every device (``aibojax.distributed``). Compile time is measured
apart (AOT ``lower().compile()``), then one timed run.
The scan body is the same every tick (half time and kick-offs are ``where`` selects,
not branches), so the time of a run of ``--ticks`` ticks is scaled to a full match of
``2 * half_duration / dt`` ticks (12000 at the defaults); ``--ticks 12000`` plays the
matches in full. Figures are also given as ratios against a batch of one match measured
in the same run. Defaults: CPU sizes 1,16,64,256 with 600 ticks; GPU sizes
1,1024,4096,16384,65536 with 1200 ticks (a tenth of a match, so that the whole sweep
stays within minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

from aibojax import distributed
from aibojax.benchmark import batch_sizes, print_table, write_report
from aibojax.config import ConfigError, load_config
from aibojax.match.abstract import MatchSimulator
from aibojax.match.config import STRATEGY_KINDS, MatchConfig, MatchJobConfig
from aibojax.strategy.player import named_strategy


def bench_size(cfg: MatchConfig, batch: int, ticks: int) -> dict:
    run_cfg = dataclasses.replace(cfg, half_duration=ticks * cfg.dt / 2)
    sim = MatchSimulator(run_cfg)
    one = sim.params(named_strategy("fuzzy_tsd"), named_strategy("all_attack"))
    # The batch sharded over every device (padded to a multiple of their count).
    params = distributed.shard(jax.tree.map(lambda x: np.broadcast_to(x, (batch,) + x.shape),
                                            one))
    play = jax.jit(jax.vmap(lambda k, p: sim.play(jax.random.wrap_key_data(k), p)))

    def keys(seed):
        return distributed.shard(jax.random.key_data(jax.random.split(jax.random.key(seed),
                                                                      batch)))

    t0 = time.perf_counter()
    compiled = play.lower(keys(0), params).compile()
    compile_s = time.perf_counter() - t0
    run_keys = keys(1)
    t0 = time.perf_counter()
    stats, _ = compiled(run_keys, params)
    jax.block_until_ready(stats)
    run_s = time.perf_counter() - t0
    stats = distributed.gather(stats, batch)
    full_ticks = 2 * int(round(cfg.half_duration / cfg.dt))
    match_ticks_per_s = batch * ticks / run_s
    row = {
        "batch": batch, "devices": jax.device_count(), "ticks": ticks, "compile_s": compile_s,
        "run_s": run_s,
        "match_ticks_per_s": match_ticks_per_s, "robot_steps_per_s": 8 * match_ticks_per_s,
        "full_matches_per_min": 60.0 * match_ticks_per_s / full_ticks,
        "goals_per_full_match": float(stats.score.sum(axis=1).mean()) * full_ticks / ticks,
    }
    mem = compiled.memory_analysis()
    if mem is not None:
        row["temp_bytes"] = int(getattr(mem, "temp_size_in_bytes", 0))
    dev = jax.devices()[0]
    if hasattr(dev, "memory_stats") and dev.memory_stats():
        row["peak_device_bytes"] = int(dev.memory_stats().get("peak_bytes_in_use", 0))
    return row


def bench_physics(args, batch: int, frames: int) -> dict:
    """One row of the physics engine: ``batch`` matches of ``args.per_side`` a side for
    ``frames`` camera frames on ``args.path``."""
    from aibojax.match import physics as ph

    match = _physics_match(args.per_side, args.path, args.localization)
    one = match.params(named_strategy("fuzzy_tsd"), named_strategy("all_attack"))
    params = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,) + x.shape), one)
    keys = jax.random.split(jax.random.key(0), batch)
    full_frames = 2 * ph.PhysicsMatchConfig().half_frames
    row = {"batch": batch, "frames": frames}
    if args.path == "mujoco":
        t0 = time.perf_counter()
        ph.run_mujoco(match, keys, params, frames=1, progress=False)  # compiles
        row["compile_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        ref, _ = ph.run_mujoco(match, keys, params, frames=frames, progress=False)
        row["run_s"] = time.perf_counter() - t0
    else:
        # One program for the kick-off and any number of frames (a traced trip count):
        # timed at 0 frames and at ``frames``, the difference is the frames' time.
        def play(k, p, n):
            return match.run_batch(jax.vmap(match.init)(k, p), p, n)[0]

        t0 = time.perf_counter()
        compiled = jax.jit(play).lower(keys, params, jnp.int32(0)).compile()
        row["compile_s"] = time.perf_counter() - t0
        jax.block_until_ready(compiled(keys, params, jnp.int32(0)))  # first-call overheads
        for name, n in (("kickoff_s", 0), ("run_s", frames)):
            for _ in range(2):  # the better of two runs
                t0 = time.perf_counter()
                ms = jax.block_until_ready(compiled(keys, params, jnp.int32(n)))
                row[name] = min(row.get(name, np.inf), time.perf_counter() - t0)
        row["run_s"] -= row["kickoff_s"]
        ref = ms.ref
        if args.profile:
            row["profile"] = _stage_profile(match, ms, params, args.localization)
    if int(np.asarray(ref.frame).min()) != frames:
        raise RuntimeError(f"a match stopped before {frames} frames: {ref.frame}")
    frames_per_s = batch * frames / row["run_s"]
    return {**row, "match_frames_per_s": frames_per_s,
            "robot_frames_per_s": 2 * args.per_side * frames_per_s,
            "full_matches_per_min": 60.0 * frames_per_s / full_frames}


@functools.lru_cache(maxsize=2)
def _physics_match(per_side: int, path: str, localization: str):
    from aibojax.match import physics as ph

    return ph.PhysicsMatch(ph.PhysicsMatchConfig(per_side=per_side, localization=localization,
                                                 physics=ph.PATH_SETTINGS[path]))


PROFILE_COLUMNS = ("batch", "stage", "match_ms_per_frame", "match_us_per_robot",
                   "loop_us_per_robot", "match_over_loop", "match_mflop_per_robot",
                   "loop_mflop_per_robot", "match_mbyte_per_robot", "loop_mbyte_per_robot")


def _stage_profile(match, ms, params, localization: str) -> list[dict]:
    """Per camera frame, each stage of the match's frame run alone on the batch's states
    (``aibojax.match.stage_profile``: render, vision, tick after vision, comm, referee,
    motion, physics, and the whole frame), against the same stages of the one-robot
    closed loop (``eval/bench_loop.py``'s world: the striker scenario, ``scene_fast``)
    with as many robots, one a world, in the same run: ms a frame of the batch, µs,
    MFLOP and MB (XLA's cost analysis) per robot of both, and the match's time over the
    loop's per robot. Every stage is its own program (compiled apart); all of them are
    timed in turn, the best of three rounds."""
    from aibojax.match.stage_profile import match_stages
    from aibojax.sim import scenarios as sc
    from aibojax.sim import stage_profile as sp

    batch = int(ms.ref.frame.shape[0])
    robots = batch * match.cfg.num_robots
    print(f"profile: {batch} matches ({robots} robots), compiling stage by stage")
    programs = {"match": sp.compile_stages(
        match_stages(match, ms, params), robots,
        {"physics": sp.physics_step_cost(match.world, ms.loop)})}
    cfg = sc.ScenarioConfig(name="striker", worlds=robots, physics="mjx",
                            localization=localization)
    world = sc.make_world(cfg)
    states = sp.scenario_states(world, cfg, robots)
    print(f"profile: the one-robot loop, {robots} worlds, compiling stage by stage")
    programs["loop"] = sp.compile_stages(
        sp.robot_stages(world, states, sp.loop_game(1, robots, states.time)), robots,
        {"physics": sp.physics_step_cost(world, states)})
    sp.time_stages(programs["match"] + programs["loop"])  # in turn, best of rounds
    rows = {k: [p.row for p in v] for k, v in programs.items()}
    loop_rows = {r["stage"]: r for r in rows["loop"]}
    out = []
    for r in rows["match"]:
        lr = loop_rows.get(r["stage"], {})
        row = {"batch": batch, "stage": r["stage"], "match_ms_per_frame": r["ms_per_frame"],
               "match_compile_s": r["compile_s"], "match_ops": r["ops"]}
        for key in ("us_per_robot", "mflop_per_robot", "mbyte_per_robot"):
            row[f"match_{key}"] = r[key]
            if lr:
                row[f"loop_{key}"] = lr[key]
        if lr:
            row["match_over_loop"] = r["us_per_robot"] / lr["us_per_robot"]
            row["loop_ops"] = lr["ops"]
        out.append(row)
    # The stages' sum beside the whole frame's time says what the split leaves out.
    total = {k: sum(r[f"{k}_us_per_robot"] for r in out if r["stage"] != "frame"
                    and f"{k}_us_per_robot" in r) for k in ("match", "loop")}
    out.append({"batch": batch, "stage": "sum of stages", "match_us_per_robot": total["match"],
                "loop_us_per_robot": total["loop"],
                "match_over_loop": total["match"] / total["loop"]})
    return out


def physics_main(args, cfg: MatchConfig) -> int:
    """``--engine physics``: the table and the JSON (see the module docstring)."""
    gpu = jax.default_backend() == "gpu"
    sizes = args.sizes or ([1, 64, 256, 1024] if gpu else [1, 2])
    frames = args.frames or 8
    rows = []
    for b in sizes:
        row = bench_physics(args, b, frames)
        abstract = bench_size(cfg, b, args.ticks or 600)
        row["abstract_full_matches_per_min"] = abstract["full_matches_per_min"]
        row["abstract_over_physics"] = (abstract["full_matches_per_min"]
                                        / row["full_matches_per_min"])
        rows.append(row)
    print(f"physics matches {args.per_side}v{args.per_side}, path {args.path}, "
          f"localization {args.localization}, backend "
          f"{jax.default_backend()}, device {jax.devices()[0]}, {frames} frames timed")
    print_table(rows, ["batch", "compile_s", "run_s", "robot_frames_per_s",
                       "full_matches_per_min", "abstract_full_matches_per_min",
                       "abstract_over_physics"])
    if args.profile and args.path == "mjx":
        print("per camera frame, each stage alone: the match against the one-robot loop "
              "with as many robots (per robot; FLOPs and bytes: XLA's cost analysis)")
        print_table([p for r in rows for p in r["profile"]], PROFILE_COLUMNS)
    write_report(args.out, "match_physics", rows, physics_path=args.path, per_side=args.per_side,
                 frames_timed=frames, localization=args.localization,
                 physics=_physics_match(args.per_side, args.path, args.localization).cfg.physics,
                 target=">= 10 full-physics two-half 4v4 matches per minute on one H100")
    return 0


def against_off_main(args, cfg: MatchConfig) -> int:
    """``--against-off``: the record of a team against switched-off opponents (see the
    module docstring), playing ``cfg.play``."""
    from aibojax.match import physics as ph
    from aibojax.match import tournament

    match = ph.PhysicsMatch(ph.PhysicsMatchConfig(
        per_side=args.per_side, half_seconds=args.half_seconds, localization=args.localization,
        physics=ph.PATH_SETTINGS[args.path], play=cfg.play))
    n = args.against_off
    params, playing = tournament.switched_off_params(match, args.strategy, n,
                                                     match.cfg.num_robots)
    print(f"{n} matches {args.per_side}v{args.per_side}, {args.strategy} against switched-off "
          f"robots, 2 x {args.half_seconds} s, play {cfg.play}, path {args.path}, localization "
          f"{args.localization}, backend {jax.default_backend()}, device {jax.devices()[0]}")
    t0 = time.perf_counter()
    books, _ = ph.play_batches(match, params, jax.random.key(args.seed), n, path=args.path)
    wall = time.perf_counter() - t0
    rec = tournament.versus_switched_off(books.score, playing)
    row = {"matches": n, "wall_s": wall, "wins": rec["wins"], "draws": rec["draws"],
           "losses": rec["losses"], "goals_for": rec["goals_for"],
           "goals_against": rec["goals_against"], "mean_goal_diff": rec["mean_goal_diff"]}
    print_table([row], list(row))
    lo, hi = rec["mean_goal_diff_ci95"]
    wlo, whi = rec["win_rate_ci95"]
    print(f"goal difference per match {rec['mean_goal_diff']:+.2f} [{lo:+.2f}, {hi:+.2f}], "
          f"win rate {rec['win_rate']:.0%} [{wlo:.0%}, {whi:.0%}]; beats the switched-off "
          f"team (interval above 0): {lo > 0}")
    write_report(args.out, "match_against_switched_off", [row], record=rec,
                 scores=np.asarray(books.score).tolist(), playing_team=playing.tolist(),
                 per_side=args.per_side, half_seconds=args.half_seconds,
                 strategy=args.strategy, play=cfg.play, physics_path=args.path,
                 localization=args.localization, physics=match.cfg.physics)
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, help="JSON output path")
    ap.add_argument("--sizes", type=batch_sizes, default=None,
                    help="comma-separated batch sizes")
    ap.add_argument("--ticks", type=int, default=None, help="ticks timed per match")
    ap.add_argument("--config", default=None, help="configs/match.yaml (default: built-in)")
    ap.add_argument("--engine", choices=("abstract", "physics"), default="abstract")
    ap.add_argument("--path", choices=("mujoco", "mjx"), default="mujoco",
                    help="physics: C MuJoCo on CPU threads, or MJX (jitted; for GPUs)")
    ap.add_argument("--per-side", type=int, default=4, help="physics: robots a team (1-4)")
    ap.add_argument("--frames", type=int, default=None, help="physics: camera frames timed")
    ap.add_argument("--localization", default="plpdl",
                    help="physics: the robots' localizer (PhysicsMatchConfig.localization; "
                    "oracle compiles far faster, for smoke tests)")
    ap.add_argument("--profile", action="store_true",
                    help="physics, mjx: also time each stage of a frame alone (compiles each)")
    ap.add_argument("--against-off", type=int, default=None, metavar="N",
                    help="physics: play N matches against switched-off robots instead")
    ap.add_argument("--strategy", default="fuzzy_tsd",
                    help="--against-off: the playing team's strategy")
    ap.add_argument("--half-seconds", type=float, default=60.0,
                    help="--against-off: s per half")
    ap.add_argument("--seed", type=int, default=0, help="--against-off: match seed")
    ap.add_argument("overrides", nargs="*", help="key=value overrides, e.g. match.dt=0.05")
    args = ap.parse_args(argv)
    try:
        cfg = load_config(MatchJobConfig, args.config, args.overrides).match
        sizes = args.sizes
    except (ConfigError, FileNotFoundError, ValueError) as e:
        ap.error(str(e))
    if args.ticks is not None and (args.ticks <= 0 or args.ticks % 2):
        ap.error(f"--ticks {args.ticks}: must be a positive even number (two halves)")
    if not 1 <= args.per_side <= 4:
        ap.error(f"--per-side {args.per_side}: must be 1 to 4")
    if args.frames is not None and args.frames < 1:
        ap.error(f"--frames {args.frames}: must be >= 1")
    if args.engine != "physics" and (args.against_off is not None or args.profile):
        ap.error("--against-off and --profile time physics matches: they need "
                 "--engine physics")
    if args.engine == "physics":
        from aibojax.match.physics import PhysicsMatchConfig

        try:
            PhysicsMatchConfig(per_side=args.per_side, localization=args.localization,
                               half_seconds=args.half_seconds)
        except ConfigError as e:
            ap.error(str(e))
        if args.against_off is not None:
            if args.against_off < 1:
                ap.error(f"--against-off {args.against_off}: must be >= 1")
            if args.strategy not in STRATEGY_KINDS:
                ap.error(f"--strategy {args.strategy!r}: must be one of {STRATEGY_KINDS}")
            return against_off_main(args, cfg)
        return physics_main(args, cfg)
    backend = jax.default_backend()
    gpu = backend == "gpu"
    sizes = sizes or ([1, 1024, 4096, 16384, 65536] if gpu else [1, 16, 64, 256])
    if sizes[0] != 1:
        sizes = [1] + sizes  # the baseline: one match, same run
    ticks = args.ticks or (1200 if gpu else 600)
    rows = [bench_size(cfg, b, ticks) for b in sizes]
    base = rows[0]["full_matches_per_min"]
    for r in rows:
        r["speedup_vs_batch_1"] = r["full_matches_per_min"] / base
    print(f"backend {backend}, device {jax.devices()[0]}, {platform.processor() or ''} "
          f"{ticks} ticks timed per match")
    print_table(rows, ["batch", "compile_s", "run_s", "match_ticks_per_s", "robot_steps_per_s",
                       "full_matches_per_min", "speedup_vs_batch_1"])
    write_report(args.out, "match", rows, ticks_timed=ticks, config=dataclasses.asdict(cfg),
                 target="10000 full matches per minute on one H100")
    return 0


if __name__ == "__main__":
    sys.exit(main())
