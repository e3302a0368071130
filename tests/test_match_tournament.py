"""Round-robin schedule and statistics against SciPy's Wilson and Student-t intervals,
on synthetic match results (no simulation)."""

import numpy as np
import pytest
from scipy import stats

from aibojax.match import render as match_render
from aibojax.match import tournament
from aibojax.match.abstract import MatchStats

NAMES = ("fuzzy_tsd", "all_attack", "all_defence")


def _stats(score: np.ndarray) -> MatchStats:
    m = len(score)
    zeros2 = np.zeros((m, 2), np.int32)
    return MatchStats(score=score, possession_ticks=zeros2, kicks=zeros2,
                      outs=np.zeros(m, np.int32), dead_link_ticks=np.zeros(m, np.int32))


def test_schedule_plays_every_pairing_n_times_from_both_ends():
    sched = tournament.round_robin(NAMES, n=6, seed=3)
    assert sched.pairings == ((0, 1), (0, 2), (1, 2))
    np.testing.assert_array_equal(np.bincount(sched.pairing), [6, 6, 6])
    for p in range(3):
        assert sched.a_is_team0[sched.pairing == p].sum() == 3
    assert len(set(sched.seed.tolist())) == len(sched.seed)  # every match its own seed


@pytest.mark.parametrize("k,n", [(0, 8), (3, 8), (8, 8), (17, 40)])
def test_wilson_interval_matches_scipy(k, n):
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="wilson")
    np.testing.assert_allclose(tournament.wilson_interval(k, n), (ci.low, ci.high), atol=1e-6)


def test_summary_counts_from_a_side_with_scipy_intervals():
    sched = tournament.round_robin(NAMES, n=6)
    rng = np.random.default_rng(0)
    score = rng.integers(0, 4, size=(len(sched.pairing), 2)).astype(np.int32)
    summary = tournament.summarize(sched, _stats(score))
    for p, rec in enumerate(summary["pairings"]):
        sel = sched.pairing == p
        a_goals = np.where(sched.a_is_team0[sel], score[sel, 0], score[sel, 1])
        b_goals = np.where(sched.a_is_team0[sel], score[sel, 1], score[sel, 0])
        gd = a_goals - b_goals
        assert (rec["a"], rec["b"]) == (NAMES[sched.pairings[p][0]], NAMES[sched.pairings[p][1]])
        assert (rec["wins"], rec["draws"], rec["losses"]) == (
            (gd > 0).sum(), (gd == 0).sum(), (gd < 0).sum())
        assert rec["mean_goal_diff"] == pytest.approx(gd.mean())
        if gd.std() > 0:
            lo, hi = stats.t.interval(0.95, len(gd) - 1, loc=gd.mean(), scale=stats.sem(gd))
            np.testing.assert_allclose(rec["mean_goal_diff_ci95"], (lo, hi), rtol=1e-9)
        assert rec["mean_goals_per_match"] == pytest.approx(score[sel].sum(axis=1).mean())
    # Per strategy: every match it played, from its own side; the records add up.
    total = sum(r["wins"] + r["draws"] + r["losses"] for r in summary["strategies"].values())
    assert total == 2 * len(sched.pairing)
    wins = sum(r["wins"] for r in summary["strategies"].values())
    losses = sum(r["losses"] for r in summary["strategies"].values())
    assert wins == losses


def test_bar_plot_takes_rates_of_zero_and_one(tmp_path):
    """Wilson bounds at a rate of 1 end a rounding error below it; the plot must cope."""
    sched = tournament.round_robin(NAMES, n=4)
    a_wins = np.where(sched.a_is_team0[:, None], [[3, 0]], [[0, 3]]).astype(np.int32)
    summary = tournament.summarize(sched, _stats(a_wins))
    assert all(p["win_rate"] == 1.0 for p in summary["pairings"])
    match_render.round_robin_bars(summary, tmp_path / "bars.png")
    assert (tmp_path / "bars.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_matches_to_separate_reaches_the_power_by_simulation():
    rng = np.random.default_rng(0)
    delta, sigma = 0.6, 2.5
    n = tournament.matches_to_separate(delta, sigma)
    assert n is not None and 100 < n < 200  # ~ ((1.96 + 0.84) * 2.5 / 0.6)^2 = 136

    def rejection_rate(m: int) -> float:
        x = rng.normal(delta, sigma, (20000, m))
        half = stats.t.ppf(0.975, m - 1) * x.std(axis=1, ddof=1) / np.sqrt(m)
        return float(np.mean(np.abs(x.mean(axis=1)) > half))

    assert abs(rejection_rate(n) - 0.8) < 0.015
    assert rejection_rate(n - 12) < 0.78
    assert tournament.matches_to_separate(0.0, 1.0) is None


def test_matches_to_rank_gives_non_overlapping_intervals_by_simulation():
    rng = np.random.default_rng(1)
    delta, sigma = 0.5, 1.5
    m = tournament.matches_to_rank(delta, sigma)
    a = rng.normal(delta, sigma, (20000, m))
    b = rng.normal(0.0, sigma, (20000, m))
    half = lambda x: 1.96 * x.std(axis=1, ddof=1) / np.sqrt(m)  # noqa: E731
    apart = a.mean(axis=1) - half(a) > b.mean(axis=1) + half(b)
    assert abs(apart.mean() - 0.8) < 0.02


def _strength_round_robin(strength: dict, n: int, seed: int) -> tuple:
    """A round robin whose goals are Poisson draws with means set by each strategy's
    ``strength`` (goals a match scored by the stronger side grow with the gap)."""
    names = tuple(strength)
    sched = tournament.round_robin(names, n=n)
    rng = np.random.default_rng(seed)
    score = np.zeros((len(sched.pairing), 2), np.int32)
    for m, (p, a_first) in enumerate(zip(sched.pairing, sched.a_is_team0, strict=True)):
        ia, ib = sched.pairings[p]
        sa, sb = strength[names[ia]], strength[names[ib]]
        ga, gb = rng.poisson(1.0 + max(sa - sb, 0)), rng.poisson(1.0 + max(sb - sa, 0))
        score[m] = (ga, gb) if a_first else (gb, ga)
    return sched, tournament.summarize(sched, _stats(score))


def test_rankings_of_two_engines_compared_with_scipy_rank_correlations():
    base = {"fuzzy_tsd": 3.0, "all_attack": 0.0, "all_defence": 2.0, "random": 1.0}
    _, first = _strength_round_robin(base, 40, 0)
    _, again = _strength_round_robin(base, 40, 1)  # same strengths, other draws
    swapped = dict(base, fuzzy_tsd=0.0, all_attack=3.0)
    _, other = _strength_round_robin(swapped, 40, 2)
    same = tournament.compare_rankings(first, again)
    assert same["agree"] and same["consistent"] and same["same_order"]
    means = lambda s: [s["strategies"][n]["mean_goal_diff"] for n in base]  # noqa: E731
    for summary, result in ((again, same), (other, tournament.compare_rankings(first, other))):
        assert result["spearman"] == pytest.approx(
            stats.spearmanr(means(first), means(summary)).statistic)
        assert result["kendall_tau"] == pytest.approx(
            stats.kendalltau(means(first), means(summary)).statistic)
    diff = tournament.compare_rankings(first, other)
    # fuzzy_tsd and all_attack swap places, both engines separating them: inconsistent
    pair = next(p for p in diff["pairs"] if {p["a"], p["b"]} == {"fuzzy_tsd", "all_attack"})
    assert pair["physics_separated"] and pair["abstract_separated"]
    assert pair["physics_order"] == -pair["abstract_order"]
    assert not diff["consistent"] and not diff["agree"] and not diff["same_order"]
    assert diff["strategies"]["fuzzy_tsd"]["physics"]["rank"] == 1
    assert diff["strategies"]["fuzzy_tsd"]["abstract"]["rank"] > 1
    with pytest.raises(ValueError, match="different strategies"):
        tournament.compare_rankings(first, _strength_round_robin(
            {"fuzzy_tsd": 1.0, "all_attack": 0.0}, 4, 0)[1])


def test_ranking_comparison_plot_is_written(tmp_path):
    strength = {"fuzzy_tsd": 1.0, "all_attack": 0.0, "all_defence": 0.5}
    _, a = _strength_round_robin(strength, 8, 0)
    _, b = _strength_round_robin(strength, 8, 1)
    match_render.ranking_comparison(tournament.compare_rankings(a, b), tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 10_000


class _Recorder:
    """Stands in for an engine: ``params`` returns its arguments."""

    def params(self, team0, team1, seed, robot_off):
        return {"seed": np.asarray(seed), "robot_off": np.asarray(robot_off)}


def test_switched_off_schedule_alternates_ends_and_scores_from_the_playing_side():
    params, playing = tournament.switched_off_params(_Recorder(), "fuzzy_tsd", 4, 8, seed=2)
    np.testing.assert_array_equal(playing, [0, 1, 0, 1])
    off = params["robot_off"]
    np.testing.assert_array_equal(off[0], [False] * 4 + [True] * 4)  # team 1 off
    np.testing.assert_array_equal(off[1], [True] * 4 + [False] * 4)
    assert len(set(params["seed"].tolist())) == 4
    score = np.array([[2, 0], [0, 1], [0, 0], [1, 3]])
    rec = tournament.versus_switched_off(score, playing)
    gf, ga = np.array([2, 1, 0, 3]), np.array([0, 0, 0, 1])
    assert (rec["wins"], rec["draws"], rec["losses"]) == (3, 1, 0)
    assert rec["goals_for"] == gf.mean() and rec["goals_against"] == ga.mean()
    half = stats.t.ppf(0.975, 3) * (gf - ga).std(ddof=1) / 2
    np.testing.assert_allclose(rec["mean_goal_diff_ci95"],
                               ((gf - ga).mean() - half, (gf - ga).mean() + half))
