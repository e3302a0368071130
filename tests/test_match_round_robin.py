"""Full-physics round robins through ``eval/eval_strategies.py --engine physics``: the
schedule plays as one batch, the statistics and plots are written, and ``--compare``
plays the abstract engine on the same schedule and compares the rankings. Tiny sizes
(1v1, a few frames, oracle localization): plumbing only, no strategy is separated.

Compiling the robots' tick, the abstract match and (on the MJX path) the physics step
takes minutes of CPU, as does a 4v4 match: these tests run only with
``AIBOJAX_SLOW_TESTS=1`` (``tests/test_match_tournament.py`` checks the comparison's
statistics on synthetic results in CI). The slow 4v4 test is the claim "a team of 4 beats a team
with its robots switched off" in physics."""

import importlib.util
import json
import os
from pathlib import Path

import jax
import pytest

from aibojax.match import physics as ph
from aibojax.match import tournament

ROOT = Path(__file__).resolve().parents[1]
SLOW = pytest.mark.skipif(not os.environ.get("AIBOJAX_SLOW_TESTS"),
                          reason="compiles for minutes; AIBOJAX_SLOW_TESTS=1 runs it")


def _eval_strategies():
    spec = importlib.util.spec_from_file_location("eval_strategies",
                                                  ROOT / "eval" / "eval_strategies.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _round_robin(tmp_path: Path, path: str) -> dict:
    """Two strategies, two matches (one from each end) of 1v1 with halves of 2 frames,
    and the abstract engine on the same schedule."""
    argv = ["--engine", "physics", "--path", path, "--per-side", "1", "--localization",
            "oracle", "--half-seconds", "0.064", "--compare", "--no-progress",
            "--out", str(tmp_path), "eval.strategies=[fuzzy_tsd,all_attack]",
            "eval.matches_per_pairing=2", "eval.batch_size=8"]
    assert _eval_strategies().main(argv) == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    for name in ("round_robin.png", "ranking_comparison.png", "results.md", "replay.npz"):
        assert (tmp_path / name).stat().st_size > 0, name
    return doc


def _check_round_robin(doc: dict) -> None:
    assert doc["engine"] == "physics" and doc["num_matches"] == 2
    assert doc["half_seconds"] == pytest.approx(0.064)
    (pairing,) = doc["summary"]["pairings"]
    assert pairing["matches"] == 2
    assert pairing["wins"] + pairing["draws"] + pairing["losses"] == 2
    # the abstract engine played the same schedule, its halves as short
    assert doc["abstract"]["summary"]["pairings"][0]["matches"] == 2
    assert doc["config"]["match"]["half_duration"] != 0.064  # config left as given
    c = doc["comparison"]
    assert c["engines"] == ["physics", "abstract"]
    assert set(c["strategies"]) == {"fuzzy_tsd", "all_attack"}
    assert [(p["a"], p["b"]) for p in c["pairs"]] == [("fuzzy_tsd", "all_attack")]


@SLOW  # about 75 s of CPU (the 1v1 tick, the abstract match and the plots compiled)
def test_physics_round_robin_and_comparison_on_the_c_path(tmp_path):
    _check_round_robin(_round_robin(tmp_path, "mujoco"))


@SLOW
def test_physics_round_robin_on_mjx_is_one_batch(tmp_path, capsys):
    doc = _round_robin(tmp_path, "mjx")
    _check_round_robin(doc)
    assert doc["path"] == "mjx" and doc["physics"] == "scene_cg"
    assert "1 batch(es) of 2 (one program)" in capsys.readouterr().out


# The claim "a team of 4 beats a team with its robots switched off", in physics: 4v4, the
# full pipeline (PLPDL), C MuJoCo, the kick play (the default). MATCHES matches of two
# HALF_SECONDS halves (11-25 minutes on a shared 2-core CPU); ``eval/bench_match.py
# --against-off`` plays it on a GPU.
MATCHES, HALF_SECONDS = 4, 30.0


@SLOW
def test_a_team_of_4_beats_a_team_switched_off():
    """Measured 2026-12-17 on this code: 4 won of 4 (1-0 each; eval/RESULTS.md,
    "Restarts: robots told where they were put"). The matches are chaotic: the code
    before the ball's cone fit won 1 and 2 of these 4, and 9 of 16 over two seeds and
    two shot aims."""
    match = ph.PhysicsMatch(ph.PhysicsMatchConfig(per_side=4, half_seconds=HALF_SECONDS))
    assert match.cfg.play == "kick"
    params, playing = tournament.switched_off_params(match, "fuzzy_tsd", MATCHES, 8)
    books, _ = ph.play_batches(match, params, jax.random.key(0), MATCHES)
    rec = tournament.versus_switched_off(books.score, playing)
    print(rec)
    assert rec["goals_against"] == 0.0  # switched-off robots never score
    assert rec["losses"] == 0 and rec["wins"] > MATCHES / 2
