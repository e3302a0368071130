"""The abstract engine's calibration table: loading checks every field and names the
wrong one; the abstract engine reads the shipped table by default; and its distributions
of ball travel after a kick and of time to reach the ball agree with fresh physics trials
(two-sample Kolmogorov-Smirnov test at the 1% level, and the means within a stated
tolerance; 8 physics trials each, so the test catches gross disagreement only). Time to
ball agrees since the table carries the walk's start-up and its response to the
approach (walking while turning toward the ball); a table of the schema before them is
rejected naming what it lacks."""

import json

import jax
import numpy as np
import pytest
from scipy import stats

from aibojax.config import ConfigError
from aibojax.io.common import TableError, write_json_document
from aibojax.match import calibrate as mc
from aibojax.match import calibration as cal
from aibojax.match.abstract import MatchSimulator
from aibojax.match.config import MatchConfig
from aibojax.motion import skills as sk

PHYSICS_TRIALS = 8


@pytest.fixture(scope="module")
def table():
    return cal.load()


def _rewritten(tmp_path, change):
    doc = json.loads(open(cal.DEFAULT_CALIBRATION).read())
    doc.pop("checksum")
    change(doc)
    path = tmp_path / "cal.json"
    write_json_document(path, doc)
    return path


@pytest.mark.parametrize("field,change", [
    ("kicks.left.speed_sd", lambda d: d["kicks"]["left"].update(speed_sd=-1.0)),
    ("walk.turn_rate", lambda d: d["walk"].pop("turn_rate")),
    ("walk.shared_turn_budget", lambda d: d["walk"].update(shared_turn_budget=1)),
    ("ball_decel", lambda d: d.update(ball_decel="fast")),
    ("kicks.block", lambda d: d["kicks"].pop("block")),
    ("schema_version", lambda d: d.update(schema_version=99)),
    ("time_to_ball", lambda d: d.update(time_to_ball=[1.0])),
    ("walk.startup_s", lambda d: d["walk"].pop("startup_s")),
    ("walk.startup_s.turn", lambda d: d["walk"]["startup_s"].update(turn=-0.1)),
    ("walk.heading_noise", lambda d: d["walk"].update(heading_noise=None)),
    ("walk.approach.yaw", lambda d: d["walk"]["approach"].update(yaw=[0.5])),
    ("walk.approach.turn", lambda d: d["walk"]["approach"].update(
        turn=d["walk"]["approach"]["turn"][::-1])),
])
def test_load_names_the_wrong_field(tmp_path, field, change):
    with pytest.raises(TableError, match=f"'{field}"):
        cal.load(_rewritten(tmp_path, change))


def test_a_version_1_table_is_rejected_naming_what_it_lacks(tmp_path):
    def old(doc):
        doc["schema_version"] = 1
        for key in ("startup_s", "heading_noise", "approach"):
            doc["walk"].pop(key)

    with pytest.raises(TableError, match="'schema_version' is 1.*'walk.startup_s'"):
        cal.load(_rewritten(tmp_path, old))


def test_abstract_engine_reads_the_table_by_default(table):
    sim = MatchSimulator(MatchConfig())
    np.testing.assert_allclose(sim.limits, table.walk, rtol=1e-6)
    assert sim.cfg.ball.decel == table.ball_decel
    speed, speed_sd, _, angle_sd = table.kick_arrays()
    np.testing.assert_allclose(sim.kick_speed, speed)
    np.testing.assert_allclose(sim.kick_angle_sd, angle_sd)
    assert (sim.cfg.robot.startup_walk_s, sim.cfg.robot.startup_turn_s) == table.startup
    np.testing.assert_allclose(sim.cfg.robot.turn_noise,
                               table.heading_noise / np.sqrt(sim.cfg.dt))
    assert sim.walk_gain == table.walk_gain
    plain = MatchSimulator(MatchConfig(calibration=None))
    assert plain.cfg.ball.decel == MatchConfig().ball.decel  # the config's own numbers
    with pytest.raises(ConfigError, match="calibration"):
        MatchConfig(calibration="no/such/table.json")


def _agree(physics: np.ndarray, abstract: np.ndarray, mean_tol: float):
    p = stats.ks_2samp(physics, abstract).pvalue
    gap = abs(physics.mean() - abstract.mean())
    print(f"physics {physics.mean():.2f} +- {physics.std():.2f}, abstract "
          f"{abstract.mean():.2f} +- {abstract.std():.2f}, KS p = {p:.3f}")
    assert p > 0.01, (physics.round(2), np.percentile(abstract, [10, 50, 90]))
    assert gap <= mean_tol * max(physics.mean(), 1e-6), (gap, physics.mean())


def test_kick_travel_agrees_with_physics():
    sim = MatchSimulator(MatchConfig())
    kick = sk.KICK_NAMES.index("straight")
    physics = mc.kick_trials(kick, np.random.default_rng(101), PHYSICS_TRIALS)["travel"]
    abstract = mc.abstract_kick_travel(sim, kick, jax.random.key(0), 400)
    _agree(physics, abstract, mean_tol=0.3)


def test_time_to_ball_agrees_with_physics():
    sim = MatchSimulator(MatchConfig())
    # A robot not there within the trial counts as the trial's length (censored).
    physics = np.minimum(mc.time_to_ball(np.random.default_rng(102), PHYSICS_TRIALS), 8.0)
    abstract = np.minimum(mc.abstract_time_to_ball(sim, np.random.default_rng(5), 400,
                                                   jax.random.key(1)), 8.0)
    assert (physics < 8.0).mean() >= 0.5  # most robots get there
    _agree(physics, abstract, mean_tol=0.3)
