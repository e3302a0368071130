"""Round robin of team strategies in the batched match simulator or in physics.

    aibojax strategies --config configs/match.yaml [--out DIR] [key=value ...]
    python eval/eval_strategies.py ...   (the same)
    python eval/eval_strategies.py --engine physics --per-side 2 --half-seconds 5 ...
    python eval/eval_strategies.py --engine physics --path mjx --per-side 4 --compare \
        match.half_duration=60 eval.matches_per_pairing=16 eval.batch_size=96

``--engine abstract`` (default) plays the abstract 2-D match; ``--engine physics``
plays full-physics closed-loop matches (``aibojax.match.physics``; ``--path mujoco``, C
MuJoCo on CPU threads, the default on a CPU, or ``--path mjx``, one jitted program per
batch of ``eval.batch_size`` matches, the default on a GPU)
of ``--per-side`` robots a team and two halves of ``--half-seconds`` (default: the
config's ``match.half_duration``), on the same schedule (``eval.strategies``,
``eval.matches_per_pairing``, ``eval.seed``) with the same statistics; it writes
``results.json``, ``results.md``, ``round_robin.png`` and ``replay.npz`` (the first
match, ``aibojax.match.replay``). On the MJX path a whole round robin of at most
``eval.batch_size`` matches (every pairing, each strategy at both ends) is one batch of
one compiled program, the pairings' strategy params batched; a longer one is played in
batches of that size by the same program. ``--compare`` then plays the abstract engine
on the same schedule (same matches, seeds and half length) and prints both standings
side by side with whether the rankings agree (``tournament.compare_rankings``: rank
correlation, non-overlapping intervals), in ``results.json`` under ``abstract`` and
``comparison`` and drawn in ``ranking_comparison.png``.

Both engines also print how many matches would separate each pairing and rank the
strategies at the measured effects (``tournament.power_analysis``; in ``results.json``
under ``power``).

Writes to ``--out`` (the config key ``eval.out``, default ``out/match/``):
``results.json`` (checksummed), ``results.md`` (table), ``round_robin.png`` (bar plot),
``ball_heatmap.png``, ``replay.gif`` (or ``.mp4``) and ``replay_trace.npz`` (the same
match for the AIBO Controller's replay: ``aibojax.controller.recording``), ``tsd.json``
(the Team Strategy Database export) and the resolved ``config.yaml``.
"""

from __future__ import annotations

import dataclasses
import datetime
import sys
import time
from pathlib import Path

import jax
import numpy as np

from aibojax.cli import JobSpec, run_job
from aibojax.config import ConfigError, config_to_dict, dump_config
from aibojax.controller.recording import save_abstract_trace
from aibojax.io.common import atomic_write_text, write_json_document
from aibojax.io.strategy_db import export_tsd
from aibojax.match import physics as physics_match
from aibojax.match import render as match_render
from aibojax.match import replay as replay_file
from aibojax.match import tournament
from aibojax.match.abstract import MatchSimulator
from aibojax.match.config import MatchJobConfig
from aibojax.progress import phase
from aibojax.strategy import tsd as tsdlib
from aibojax.strategy.player import named_strategy


def _fmt_ci(x, ci, pct=False):
    if pct:
        return f"{100 * x:.0f}% [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]"
    return f"{x:+.2f} [{ci[0]:+.2f}, {ci[1]:+.2f}]"


def results_table(summary: dict) -> str:
    lines = ["| A | B | n | A wins | draws | A losses | mean goal diff (A-B) | goals/match |",
             "|---|---|---|---|---|---|---|---|"]
    for p in summary["pairings"]:
        lines.append(
            f"| {p['a']} | {p['b']} | {p['matches']} | "
            f"{_fmt_ci(p['win_rate'], p['win_rate_ci95'], True)} | "
            f"{_fmt_ci(p['draw_rate'], p['draw_rate_ci95'], True)} | "
            f"{_fmt_ci(p['loss_rate'], p['loss_rate_ci95'], True)} | "
            f"{_fmt_ci(p['mean_goal_diff'], p['mean_goal_diff_ci95'])} | "
            f"{p['mean_goals_per_match']:.2f} |")
    lines += ["", "| strategy | n | wins | draws | losses | mean goal diff |",
              "|---|---|---|---|---|---|"]
    for name, r in summary["strategies"].items():
        lines.append(
            f"| {name} | {r['matches']} | {_fmt_ci(r['win_rate'], r['win_rate_ci95'], True)} | "
            f"{_fmt_ci(r['draw_rate'], r['draw_rate_ci95'], True)} | "
            f"{_fmt_ci(r['loss_rate'], r['loss_rate_ci95'], True)} | "
            f"{_fmt_ci(r['mean_goal_diff'], r['mean_goal_diff_ci95'])} |")
    return "\n".join(lines) + "\n"


def power_table(power: dict) -> str:
    """Markdown of ``tournament.power_analysis``: matches needed to separate each pairing
    and to rank neighbours in the standings."""
    pct = f"{100 * power['level']:.0f}% intervals, power {power['power']:.0%}"
    need = lambda n: "never (no effect)" if n is None else str(n)  # noqa: E731
    lines = [f"Matches needed ({pct}, effects and spreads as measured):", "",
             "| A | B | n | mean goal diff | sd | matches per pairing to separate |",
             "|---|---|---|---|---|---|"]
    for p in power["pairings"]:
        lines.append(f"| {p['a']} | {p['b']} | {p['n']} | {p['mean_goal_diff']:+.2f} | "
                     f"{p['sd']:.2f} | {need(p['matches_needed'])} |")
    lines += ["", "| higher | lower | gap | pooled sd | matches per strategy to rank |",
              "|---|---|---|---|---|"]
    for r in power["ranking"]:
        lines.append(f"| {r['higher']} | {r['lower']} | {r['gap']:+.2f} | {r['sd']:.2f} | "
                     f"{need(r['matches_per_strategy'])} |")
    return "\n".join(lines) + "\n"


def _add_arguments(parser) -> None:
    parser.add_argument("--engine", choices=("abstract", "physics"), default="abstract",
                        help="match engine (default abstract)")
    parser.add_argument("--per-side", type=int, default=2, help="physics: robots a team (1-4)")
    parser.add_argument("--half-seconds", type=float, default=None,
                        help="physics: s per half (default: match.half_duration)")
    parser.add_argument("--path", choices=physics_match.PATHS, default=None,
                        help="physics: C MuJoCo on CPU threads, or MJX (one jitted program "
                        "per batch; for GPUs). Default: mjx on a GPU, else mujoco")
    parser.add_argument("--localization", default="plpdl",
                        help="physics: the robots' localizer (PhysicsMatchConfig.localization)")
    parser.add_argument("--compare", action="store_true",
                        help="physics: also play the abstract engine on the same schedule and "
                        "compare the rankings")


SPEC = JobSpec(name="strategies", description=__doc__, config=MatchJobConfig,
               default_config="configs/match.yaml", out_key="eval.out",
               add_arguments=_add_arguments)


def main(argv: list[str] | None = None) -> int:
    """Command line entry; returns the exit status (2 for a user mistake)."""
    return run_job(SPEC, run, argv)


def run(cfg: MatchJobConfig, args) -> int:
    progress = not args.no_progress
    physics = getattr(args, "engine", "abstract") == "physics"
    if getattr(args, "compare", False) and not physics:
        print("error: --compare plays the abstract engine beside physics: it needs "
              "--engine physics", file=sys.stderr)
        return 2
    ev = cfg.eval
    out = Path(ev.out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    export_tsd(out / "tsd.json", tsdlib.to_arrays(tsdlib.build_tsd()))
    if physics:
        return run_physics(cfg, args, out, progress)

    sim = MatchSimulator(cfg.match, trace_every=ev.heatmap_every)
    sched = tournament.round_robin(ev.strategies, ev.matches_per_pairing, ev.seed)
    params = tournament.schedule_params(sim, sched)
    print(f"{len(sched.pairing)} matches of {sim.num_ticks} ticks ({jax.default_backend()}), "
          f"batches of {ev.batch_size}")
    t0 = time.perf_counter()
    stats, trace = tournament.play_batches(sim, params, jax.random.key(ev.seed), ev.batch_size,
                                           progress)
    wall = time.perf_counter() - t0
    summary = tournament.summarize(sched, stats)
    power = tournament.power_analysis(sched, stats)
    table = results_table(summary) + "\n" + power_table(power)
    print(table)

    with phase("plotting the round robin and the ball heatmap", progress):
        match_render.round_robin_bars(summary, out / "round_robin.png")
        match_render.ball_heatmap(trace.ball_xy, out / "ball_heatmap.png",
                                  title=f"ball positions, {len(sched.pairing)} matches")
    replay_sim = MatchSimulator(cfg.match, trace_every=1)
    ticks = int(round(ev.replay_seconds / cfg.match.dt))
    replay_path = out / f"replay.{ev.replay_format}"
    with phase(f"replay: {ev.strategies[0]} vs {ev.strategies[1]}, {ev.replay_seconds} s",
               progress):
        p0 = replay_sim.params(named_strategy(ev.strategies[0]),
                               named_strategy(ev.strategies[1]), seed=ev.seed)
        run_replay = jax.jit(lambda k, p: replay_sim.run(replay_sim.init(k, p), p, ticks)[1])
        replay_trace = run_replay(jax.random.key(ev.seed + 1), p0)
        match_render.replay(replay_trace, replay_path, cfg.match.dt, fmt=ev.replay_format,
                            every=2, fps=5, teams=(ev.strategies[0], ev.strategies[1]))
        # The same match for the AIBO Controller's replay (team 0 red: robots 0-3).
        robots = np.asarray(replay_trace.poses).shape[1]
        save_abstract_trace(out / "replay_trace.npz", replay_trace, cfg.match.dt,
                            teams=[int(i >= robots // 2) for i in range(robots)],
                            meta={"strategies": list(ev.strategies[:2]), "seed": ev.seed})

    doc = {
        "format": "aibojax.match_results", "schema_version": 1,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "backend": jax.default_backend(), "device": str(jax.devices()[0]),
        "wall_seconds": wall, "num_matches": int(len(sched.pairing)),
        "config": config_to_dict(cfg), "summary": summary, "power": power,
        "totals": {
            "outs_per_match": float(np.mean(stats.outs)),
            "kicks_per_match": float(np.mean(stats.kicks.sum(axis=1))),
            "dead_link_robot_ticks_per_match": float(np.mean(stats.dead_link_ticks)),
        },
        "replay": {"file": replay_path.name, "trace": "replay_trace.npz",
                   "strategies": list(ev.strategies[:2]),
                   "seconds": ev.replay_seconds},
    }
    write_json_document(out / "results.json", doc)
    atomic_write_text(out / "results.md", f"# Round robin ({len(sched.pairing)} matches, "
                      f"{jax.default_backend()}, {wall:.0f} s)\n\n" + table)
    print(f"wrote {out}/ in {time.perf_counter() - t0:.0f} s")
    return 0


def run_physics(cfg: MatchJobConfig, args, out: Path, progress: bool) -> int:
    """The round robin in full physics (see the module docstring)."""
    ev = cfg.eval
    path = args.path or ("mjx" if jax.default_backend() == "gpu" else "mujoco")
    half = cfg.match.half_duration if args.half_seconds is None else args.half_seconds
    try:
        match_cfg = physics_match.PhysicsMatchConfig(
            per_side=args.per_side, half_seconds=half, localization=args.localization,
            physics=physics_match.PATH_SETTINGS[path], play=cfg.match.play)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    match = physics_match.PhysicsMatch(match_cfg)
    sched = tournament.round_robin(ev.strategies, ev.matches_per_pairing, ev.seed)
    params = tournament.schedule_params(match, sched)
    batch = min(ev.batch_size, len(sched.pairing))
    print(f"{len(sched.pairing)} physics matches {args.per_side}v{args.per_side} of "
          f"2 x {half} s, play {match_cfg.play} ({jax.default_backend()}, path {path}, "
          f"{match.cfg.physics}), "
          f"{-(-len(sched.pairing) // batch)} batch(es) of {batch} (one program)")
    t0 = time.perf_counter()
    books, rec = physics_match.play_batches(match, params, jax.random.key(ev.seed),
                                            batch, progress,
                                            replay_every=replay_file.REPLAY_EVERY, path=path)
    wall = time.perf_counter() - t0
    summary = tournament.summarize(sched, books)
    power = tournament.power_analysis(sched, books)
    table = results_table(summary) + "\n" + power_table(power)
    print(table)
    match_render.round_robin_bars(summary, out / "round_robin.png")
    compared = {}
    if args.compare:
        compared = compare_abstract(cfg, sched, half, summary, out, progress)
        if args.per_side != 4:
            print(f"note: physics played {args.per_side}v{args.per_side}, the abstract engine "
                  "4v4")
        table += "\n" + compared.pop("table")
    replay_file.save(out / "replay.npz", jax.tree.map(lambda x: x[0], rec), match.team,
                     meta={"strategies": [sched.strategies[i] for i in
                                          sched.pairings[sched.pairing[0]]],
                           "team0_is_a": bool(sched.a_is_team0[0]), "seed": ev.seed})
    doc = {
        "format": "aibojax.match_results", "schema_version": 1, "engine": "physics",
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "backend": jax.default_backend(), "device": str(jax.devices()[0]),
        "wall_seconds": wall, "num_matches": int(len(sched.pairing)),
        "per_side": args.per_side, "half_seconds": half, "path": path,
        "physics": match.cfg.physics, "localization": args.localization,
        "config": config_to_dict(cfg), "summary": summary, "power": power,
        "totals": {"outs_per_match": float(np.mean(books.outs)),
                   "goals_per_match": float(np.mean(books.score.sum(axis=1)))},
        "replay": {"file": "replay.npz"}, **compared,
    }
    write_json_document(out / "results.json", doc)
    atomic_write_text(out / "results.md", f"# Round robin in physics ({len(sched.pairing)} "
                      f"matches, {args.per_side}v{args.per_side}, {jax.default_backend()}, "
                      f"{wall:.0f} s)\n\n" + table)
    print(f"wrote {out}/ in {time.perf_counter() - t0:.0f} s")
    return 0


def compare_abstract(cfg: MatchJobConfig, sched: tournament.Schedule, half: float,
                     physics_summary: dict, out: Path, progress: bool) -> dict:
    """The abstract engine on ``sched`` with halves of ``half`` s, its standings next to
    the physics ones (printed, drawn in ``ranking_comparison.png``). Returns {"abstract":
    its summary, power and wall time, "comparison": ``tournament.compare_rankings``,
    "table": markdown of both}."""
    sim = MatchSimulator(dataclasses.replace(cfg.match, half_duration=half))
    t0 = time.perf_counter()
    stats, _ = tournament.play_batches(sim, tournament.schedule_params(sim, sched),
                                       jax.random.key(cfg.eval.seed), cfg.eval.batch_size,
                                       progress)
    wall = time.perf_counter() - t0
    summary = tournament.summarize(sched, stats)
    comparison = tournament.compare_rankings(physics_summary, summary)
    table = comparison_table(comparison)
    print(table)
    match_render.ranking_comparison(comparison, out / "ranking_comparison.png")
    return {"abstract": {"summary": summary, "power": tournament.power_analysis(sched, stats),
                         "wall_seconds": wall,
                         "goals_per_match": float(np.mean(stats.score.sum(axis=1)))},
            "comparison": comparison, "table": table}


def comparison_table(c: dict) -> str:
    """Markdown of ``tournament.compare_rankings``: both standings side by side, the
    pairs, and the verdict."""
    e1, e2 = c["engines"]
    per = c["strategies"]
    lines = [f"| strategy | {e1}: mean goal diff | rank | {e2}: mean goal diff | rank |",
             "|---|---|---|---|---|"]
    for name in sorted(per, key=lambda n: per[n][e1]["rank"]):
        a, b = per[name][e1], per[name][e2]
        lines.append(f"| {name} | {_fmt_ci(a['mean_goal_diff'], a['mean_goal_diff_ci95'])} | "
                     f"{a['rank']} | {_fmt_ci(b['mean_goal_diff'], b['mean_goal_diff_ci95'])} "
                     f"| {b['rank']} |")
    sign = {1: ">", -1: "<", 0: "="}
    lines += ["", f"| pair | {e1} | {e2} |", "|---|---|---|"]
    for p in c["pairs"]:
        cell = lambda e, p=p: (f"{sign[p[e + '_order']]}"  # noqa: E731
                               f"{' (separated)' if p[e + '_separated'] else ''}")
        lines.append(f"| {p['a']} vs {p['b']} | {cell(e1)} | {cell(e2)} |")
    corr = lambda x: "undefined (all tied)" if x is None else f"{x:+.2f}"  # noqa: E731
    lines += ["", f"Spearman rank correlation {corr(c['spearman'])}, Kendall tau "
              f"{corr(c['kendall_tau'])}; same order: {c['same_order']}; the rankings "
              f"{tournament.verdict(c)}."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
