"""Round robins of strategies over batches of simulated matches, and their statistics.

Every pairing (A, B) of distinct strategies plays ``n`` seeded matches; A is team 0 in
even-numbered matches and team 1 in odd ones, so neither side's kick-off or end is
favoured. Results are from A's point of view: wins, draws, losses with Wilson 95%
intervals of the rates, and the mean goal difference with a Student-t 95% interval.

How many matches separate two strategies (``matches_to_separate``, ``power_analysis``):
with per-match goal-difference standard deviation sigma and true mean goal difference
delta, a pairing is separated when its t interval excludes zero; the smallest n doing so
with probability ``power`` follows from the noncentral t distribution. Two strategies
are told apart in the standings when their per-strategy intervals do not overlap; with m
matches each that needs ``delta * sqrt(m) / sigma >= 2 z + sqrt(2) z_power`` (normal
approximation, equal spreads).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import jax
import numpy as np
from scipy import stats as sps
from tqdm import tqdm

from aibojax import distributed
from aibojax.match.abstract import MatchParams, MatchSimulator, MatchStats
from aibojax.stats import mean_interval, wilson_interval
from aibojax.strategy.player import named_strategy


@dataclass(frozen=True)
class Schedule:
    """M matches: ``pairing`` (M,) index into ``pairings``; ``a_is_team0`` (M,) bool;
    ``seed`` (M,) int."""

    strategies: tuple[str, ...]
    pairings: tuple[tuple[int, int], ...]
    pairing: np.ndarray
    a_is_team0: np.ndarray
    seed: np.ndarray


def round_robin(strategies: tuple[str, ...], n: int, seed: int = 0) -> Schedule:
    pairings = tuple(itertools.combinations(range(len(strategies)), 2))
    pairing = np.repeat(np.arange(len(pairings)), n)
    a_first = np.tile(np.arange(n) % 2 == 0, len(pairings))
    seeds = seed * 1_000_003 + np.arange(len(pairing))
    return Schedule(tuple(strategies), pairings, pairing, a_first, seeds)


def schedule_params(sim: MatchSimulator, sched: Schedule) -> MatchParams:
    """MatchParams with leading axis M, one per scheduled match."""
    per_match = []
    for p, a_first, s in zip(sched.pairing, sched.a_is_team0, sched.seed, strict=True):
        ia, ib = sched.pairings[p]
        a, b = named_strategy(sched.strategies[ia]), named_strategy(sched.strategies[ib])
        team0, team1 = (a, b) if a_first else (b, a)
        per_match.append(sim.params(team0, team1, seed=int(s)))
    return jax.tree.map(lambda *x: np.stack(x), *per_match)


def play_batches(sim: MatchSimulator, params: MatchParams, key: jax.Array,
                 batch_size: int, progress: bool = True):
    """Play every match of ``params`` (leading axis M) in batches of ``batch_size`` (the
    last one padded, so one program serves all), each batch sharded over every device
    (``aibojax.distributed``). Match m plays with ``split(key, M)[m]`` whatever the batch
    size or device count. Returns (MatchStats, trace) as NumPy with leading axis M; trace
    is None without ``sim.trace_every``."""
    m = jax.tree.leaves(params)[0].shape[0]
    play = play_one(sim)
    keys = jax.random.split(key, m)
    stats_out, trace_out = [], []
    starts = range(0, m, batch_size)
    for start in tqdm(starts, desc="matches", unit="batch", disable=not progress):
        idx = np.minimum(np.arange(start, start + batch_size), m - 1)
        batch = jax.tree.map(lambda x, i=idx: np.asarray(x)[i], params)
        stats, trace = distributed.batch_map(play, (keys[idx], batch))
        keep = slice(0, min(batch_size, m - start))
        stats_out.append(jax.tree.map(lambda x, k=keep: x[k], stats))
        if trace is not None:
            trace_out.append(jax.tree.map(lambda x, k=keep: x[k], trace))
    cat = lambda parts: jax.tree.map(lambda *x: np.concatenate(x), *parts)  # noqa: E731
    return cat(stats_out), (cat(trace_out) if trace_out else None)


@functools.cache
def play_one(sim: MatchSimulator):
    """``sim.play`` on one (key, params) element: one function per simulator, so
    ``batch_map`` compiles it once."""
    return lambda element: sim.play(*element)


def goal_differences(sched: Schedule, stats: MatchStats) -> np.ndarray:
    """(M,) goals of strategy A minus goals of B in each match."""
    score = np.asarray(stats.score)
    diff = score[:, 0] - score[:, 1]
    return np.where(sched.a_is_team0, diff, -diff)


def _record(gd: np.ndarray) -> dict:
    n = int(gd.size)
    w, d, l_ = int((gd > 0).sum()), int((gd == 0).sum()), int((gd < 0).sum())
    mean, lo, hi = mean_interval(gd)
    return {
        "matches": n, "wins": w, "draws": d, "losses": l_,
        "win_rate": w / n, "win_rate_ci95": wilson_interval(w, n),
        "draw_rate": d / n, "draw_rate_ci95": wilson_interval(d, n),
        "loss_rate": l_ / n, "loss_rate_ci95": wilson_interval(l_, n),
        "mean_goal_diff": mean, "mean_goal_diff_ci95": (lo, hi),
    }


def summarize(sched: Schedule, stats: MatchStats) -> dict:
    """Per pairing (from A's side) and per strategy (over all its matches) records."""
    gd = goal_differences(sched, stats)
    score = np.asarray(stats.score)
    pairings = []
    for p, (ia, ib) in enumerate(sched.pairings):
        sel = sched.pairing == p
        rec = _record(gd[sel])
        rec.update(a=sched.strategies[ia], b=sched.strategies[ib],
                   mean_goals_per_match=float(score[sel].sum(axis=1).mean()))
        pairings.append(rec)
    per_strategy = {}
    for i, name in enumerate(sched.strategies):
        as_a = np.array([sched.pairings[p][0] == i for p in sched.pairing])
        as_b = np.array([sched.pairings[p][1] == i for p in sched.pairing])
        per_strategy[name] = _record(np.concatenate([gd[as_a], -gd[as_b]]))
    return {"pairings": pairings, "strategies": per_strategy}


MAX_MATCHES = 100_000  # ``matches_to_separate`` answers None beyond this


def matches_to_separate(delta: float, sigma: float, level: float = 0.95,
                        power: float = 0.8) -> int | None:
    """Smallest n >= 2 for which the Student-t interval (``level``) of the mean of n
    goal differences excludes 0 with probability ``power``, when one match's goal
    difference has mean ``delta`` and standard deviation ``sigma`` (goals). None when
    even ``MAX_MATCHES`` do not (delta 0 or tiny)."""
    if sigma <= 0:
        return 2 if delta != 0 else None
    if delta == 0:
        return None

    def achieved(n: int) -> float:
        t = sps.t.ppf(0.5 + level / 2, n - 1)
        nc = abs(delta) * math.sqrt(n) / sigma
        return float(sps.nct.sf(t, n - 1, nc) + sps.nct.cdf(-t, n - 1, nc))

    if achieved(MAX_MATCHES) < power:
        return None
    lo, hi = 2, MAX_MATCHES  # achieved() grows with n
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (mid + 1, hi) if achieved(mid) < power else (lo, mid)
    return lo


def matches_to_rank(delta: float, sigma: float, level: float = 0.95,
                    power: float = 0.8) -> int | None:
    """Matches per strategy for the ``level`` intervals of two strategies' mean goal
    differences (true gap ``delta``, per-match spread ``sigma``) not to overlap with
    probability ``power`` (normal approximation); None for delta 0."""
    if delta == 0:
        return None
    z, zp = sps.norm.ppf(0.5 + level / 2), sps.norm.ppf(power)
    return max(2, math.ceil(((2 * z + math.sqrt(2) * zp) * sigma / abs(delta)) ** 2))


def power_analysis(sched: Schedule, stats, level: float = 0.95, power: float = 0.8) -> dict:
    """From a measured round robin: per pairing its mean goal difference, spread and the
    matches per pairing that separate it (``matches_to_separate``); per pair of
    strategies adjacent in the standings the matches per strategy that rank them
    (``matches_to_rank``, pooled spread). Effects are the measured means, so the figures
    are estimates that are only as good as the round robin that gave them."""
    gd = goal_differences(sched, stats)
    pairings = []
    for p, (ia, ib) in enumerate(sched.pairings):
        x = gd[sched.pairing == p].astype(np.float64)
        mean, sd = float(x.mean()), float(x.std(ddof=1)) if x.size > 1 else float("nan")
        pairings.append({"a": sched.strategies[ia], "b": sched.strategies[ib],
                         "n": int(x.size), "mean_goal_diff": mean, "sd": sd,
                         "matches_needed": matches_to_separate(mean, sd, level, power)})
    per = {}
    for i, name in enumerate(sched.strategies):
        as_a = np.array([sched.pairings[p][0] == i for p in sched.pairing])
        as_b = np.array([sched.pairings[p][1] == i for p in sched.pairing])
        per[name] = np.concatenate([gd[as_a], -gd[as_b]]).astype(np.float64)
    order = sorted(per, key=lambda k: -per[k].mean())
    ranks = []
    for hi, lo in itertools.pairwise(order):
        sd = math.sqrt((per[hi].var(ddof=1) + per[lo].var(ddof=1)) / 2)
        delta = float(per[hi].mean() - per[lo].mean())
        ranks.append({"higher": hi, "lower": lo, "gap": delta, "sd": sd,
                      "matches_per_strategy": matches_to_rank(delta, sd, level, power)})
    return {"level": level, "power": power, "pairings": pairings, "ranking": ranks}


def compare_rankings(first: dict, second: dict, engines: tuple[str, str] = ("physics",
                                                                            "abstract")
                     ) -> dict:
    """Two engines' standings on the same schedule (``summarize`` outputs ``first`` and
    ``second``, the same strategies). Per strategy: each engine's mean goal difference,
    its 95% interval and its rank (1 = best). Spearman's rank correlation and Kendall's
    tau of the strategies' means (None when an engine ties them all). Per pair of
    strategies: each engine's order and whether it separates them (intervals not
    overlapping). ``consistent``: no pair that
    both engines separate is in opposite orders; ``same_order``: the same ranking;
    ``agree``: consistent, and every pair one engine separates the other has in the same
    order (separated or not)."""
    names = list(first["strategies"])
    if sorted(names) != sorted(second["strategies"]):
        raise ValueError(f"the engines ranked different strategies: {names} and "
                         f"{list(second['strategies'])}")
    means = {e: np.array([s["strategies"][n]["mean_goal_diff"] for n in names])
             for e, s in zip(engines, (first, second), strict=True)}
    ci = {e: np.array([s["strategies"][n]["mean_goal_diff_ci95"] for n in names])
          for e, s in zip(engines, (first, second), strict=True)}
    ranks = {e: sps.rankdata(-m, method="min").astype(int) for e, m in means.items()}
    per = {n: {e: {"mean_goal_diff": float(means[e][i]),
                   "mean_goal_diff_ci95": [float(x) for x in ci[e][i]],
                   "rank": int(ranks[e][i])} for e in engines} for i, n in enumerate(names)}
    pairs, consistent, agree = [], True, True
    for i, j in itertools.combinations(range(len(names)), 2):
        row = {"a": names[i], "b": names[j]}
        for e in engines:
            row[f"{e}_order"] = int(np.sign(means[e][i] - means[e][j]))  # +1: a above b
            row[f"{e}_separated"] = bool(ci[e][i, 0] > ci[e][j, 1] or ci[e][j, 0] > ci[e][i, 1])
        e1, e2 = engines
        opposite = row[f"{e1}_order"] * row[f"{e2}_order"] < 0
        if row[f"{e1}_separated"] and row[f"{e2}_separated"] and opposite:
            consistent = False
        if (row[f"{e1}_separated"] or row[f"{e2}_separated"]) and opposite:
            agree = False
        pairs.append(row)
    # None where an engine ties every strategy (no rank correlation exists).
    constant = any(np.ptp(m) == 0 for m in means.values())
    rho = None if constant else float(sps.spearmanr(*means.values()).statistic)
    tau = None if constant else float(sps.kendalltau(*means.values()).statistic)
    return {"engines": list(engines), "strategies": per, "pairs": pairs, "spearman": rho,
            "kendall_tau": tau, "consistent": consistent, "agree": agree and consistent,
            "same_order": bool(np.array_equal(ranks[engines[0]], ranks[engines[1]]))}



def verdict(comparison: dict) -> str:
    """``compare_rankings``' verdict in words: "agree: ...", "consistent: ..." or
    "disagree: ..."."""
    if comparison["agree"]:
        return "agree: no pair either engine separates is ordered the other way"
    if comparison["consistent"]:
        return "consistent: no pair both engines separate is ordered oppositely"
    return "disagree: a pair both engines separate is ordered oppositely"

def switched_off_params(engine, strategy: str, n: int, num_robots: int, seed: int = 0):
    """``n`` matches of ``strategy`` against a team whose robots are all switched off
    (``robot_off``), the playing team team 0 in even matches and team 1 in odd ones (so
    neither kick-off nor end is favoured). ``engine``: a ``MatchSimulator`` or a
    ``PhysicsMatch`` (anything with ``params(team0, team1, seed=, robot_off=)``) of
    ``num_robots`` robots, team 0 the first half. Returns (params with leading axis n,
    playing team (n,) int)."""
    playing = np.arange(n) % 2
    side = np.arange(num_robots) // (num_robots // 2)
    s = named_strategy(strategy)
    per_match = [engine.params(s, s, seed=seed * 1_000_003 + i, robot_off=side != playing[i])
                 for i in range(n)]
    return jax.tree.map(lambda *x: np.stack(x), *per_match), playing


def versus_switched_off(score: np.ndarray, playing: np.ndarray) -> dict:
    """The playing team's record from final scores ``score`` (n, 2) of
    ``switched_off_params`` matches: wins, draws, losses with Wilson intervals, its mean
    goal difference with a t interval, and its goals for and against per match (mean
    with t interval)."""
    score = np.asarray(score)
    idx = np.arange(len(score))
    gf, ga = score[idx, playing], score[idx, 1 - playing]
    rec = _record(gf - ga)
    for name, x in (("goals_for", gf), ("goals_against", ga)):
        mean, lo, hi = mean_interval(x)
        rec[name], rec[f"{name}_ci95"] = mean, (lo, hi)
    return rec
