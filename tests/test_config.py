"""Job configs: YAML files are overrides of the dataclass defaults only, errors name the
full dotted key (prefixed by the loader), ranges are checked on every construction, and
every robot and field number has one source."""

import ast
import dataclasses
import importlib
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from _scripts import load_script

from aibojax import field as fieldlib
from aibojax.config import ConfigError, check_fields, dump_config, load_config
from aibojax.learn.walk_training import WalkTrainConfig
from aibojax.localization.evaluation import LocalizationEvalConfig
from aibojax.localization.observation import SensorSim
from aibojax.localization.params import LocalizationParams
from aibojax.match.config import CommConfig, MatchConfig, MatchJobConfig, PerceptionConfig
from aibojax.robot import constants as C
from aibojax.strategy import behaviors as bh
from aibojax.vision import camera
from aibojax.vision.pipeline import VisionConfig

REPO = Path(__file__).resolve().parents[1]
JOBS = {  # every configs/*.yaml and the dataclass it configures (module, class)
    "leg_odometry": ("aibojax.sim.scenarios", "ScenarioConfig"),
    "localization": ("aibojax.localization.evaluation", "LocalizationEvalConfig"),
    "match": ("aibojax.match.config", "MatchJobConfig"),
    "scenarios": ("aibojax.sim.scenarios", "ScenarioConfig"),
    "vision": ("aibojax.vision.pipeline", "VisionConfig"),
    "walk": ("aibojax.learn.walk_training", "WalkTrainConfig"),
    "walk_gpu": ("aibojax.learn.walk_training", "WalkTrainConfig"),
}


def _job(name: str) -> type:
    module, cls = JOBS[name]
    return getattr(importlib.import_module(module), cls)


def _leaves(data: dict, default, prefix=""):
    """(key, yaml value, built value, default value) of every YAML leaf; a list replaces
    the whole default, so it is one leaf."""
    for key, value in data.items():
        d = getattr(default, key)
        if isinstance(value, dict) and dataclasses.is_dataclass(d):
            yield from _leaves(value, d, f"{prefix}{key}.")
        else:
            yield prefix + key, d


def test_every_yaml_file_is_a_known_job():
    assert {p.stem for p in (REPO / "configs").glob("*.yaml")} == set(JOBS)


@pytest.mark.parametrize("name", sorted(JOBS))
def test_yaml_files_are_overrides_only(name):
    """Each key of a YAML file changes its default: a default repeated in YAML would be a
    second source of that number."""
    path = REPO / "configs" / f"{name}.yaml"
    cls = _job(name)
    cfg = load_config(cls, path)
    data = yaml.safe_load(path.read_text()) or {}
    repeated = []
    for key, default in _leaves(data, cls()):
        built = cfg
        for part in key.split("."):
            built = getattr(built, part)
        if built == default:
            repeated.append(key)
    assert repeated == [], f"{path.name} repeats the defaults of {repeated}"


def test_overrides_only_check_can_fail(tmp_path):
    path = tmp_path / "match.yaml"
    path.write_text("match:\n  dt: 0.1\n  perception:\n    fov_deg: 56.9\n")
    data = yaml.safe_load(path.read_text())
    assert [k for k, d in _leaves(data, MatchJobConfig())] == ["match.dt",
                                                               "match.perception.fov_deg"]
    cfg = load_config(MatchJobConfig, path)
    assert cfg == MatchJobConfig()  # every key repeats a default


@pytest.mark.parametrize("cls, overrides, key", [
    (MatchJobConfig, ["match.comm.timer_threshold=2"], "match.comm.timer_threshold"),
    (MatchJobConfig, ["match.comm.send_period=12"], "match.comm.send_period"),
    (MatchJobConfig, ["match.ball.restitution=1.5"], "match.ball.restitution"),
    (MatchJobConfig, ["eval.strategies=[fuzzy_tsd, nope]"], "eval.strategies[1]"),
    (MatchJobConfig, ["match.robot.radius=abc"], "match.robot.radius"),
    (MatchJobConfig, ["match.play=pass"], "match.play"),
    (WalkTrainConfig, ["cells.backward=[true, true]"], "cells.backward"),
    (WalkTrainConfig, ["cells.types=[{name: a, fall: -1}]"], "cells.types[0].fall"),
    (WalkTrainConfig, ["warmup_seconds=9"], "warmup_seconds"),
    (LocalizationEvalConfig, ["params.belief=1.5"], "params.belief"),
    (LocalizationEvalConfig, ["params.obs_sigma_bearing=.nan"], "params.obs_sigma_bearing"),
    (LocalizationEvalConfig, ["methods=[plpdl]"], "methods[0]"),
    (LocalizationEvalConfig, ["methods=['kalman:3']"], "methods[0]"),
    (VisionConfig, ["gain_min=2.0"], "gain_max"),
])
def test_errors_name_the_full_dotted_key(cls, overrides, key):
    with pytest.raises(ConfigError) as info:
        load_config(cls, None, overrides)
    assert info.value.key == key
    assert str(info.value).startswith(f"config key '{key}'")


def test_ranges_are_checked_on_direct_construction_too():
    with pytest.raises(ConfigError, match=r"^config key 'dt' = 0\.0: must be > 0$"):
        MatchConfig(dt=0.0)
    with pytest.raises(ConfigError, match="'latency'"):
        CommConfig(latency=-1)
    with pytest.raises(ConfigError, match="'comm.timer_threshold'"):
        MatchConfig(comm=CommConfig(timer_threshold=2))
    # A pytree (traced under jit) is checked by the loader or on request, not in __init__.
    bad = LocalizationParams(injection=2.0)
    with pytest.raises(ConfigError, match="'injection' = 2.0"):
        check_fields(bad)


def test_localization_params_load_from_yaml(tmp_path):
    path = tmp_path / "loc.yaml"
    path.write_text("robots: 3\nparams:\n  obs_sigma_bearing: 0.1\n  injection: 0.2\n")
    cfg = load_config(LocalizationEvalConfig, path, ["params.belief=0.4"])
    assert cfg.robots == 3
    assert cfg.params == LocalizationParams(obs_sigma_bearing=0.1, injection=0.2, belief=0.4)


def _config_classes():
    """Every dataclass of aibojax with a ranged field (``metadata={"check": ...}``)."""
    for path in sorted((REPO / "aibojax").rglob("*.py")):
        if "metadata=" not in path.read_text():
            continue
        parts = path.relative_to(REPO).with_suffix("").parts
        mod = importlib.import_module(".".join(p for p in parts if p != "__init__"))
        for obj in vars(mod).values():
            if (isinstance(obj, type) and dataclasses.is_dataclass(obj)
                    and obj.__module__ == mod.__name__
                    and any("check" in f.metadata for f in dataclasses.fields(obj))):
                yield obj


def test_every_ranged_config_checks_itself():
    """A config dataclass with ranges is ``@checked``; only pytrees (their ``__init__`` runs
    under jit) are left to the loader and to ``check_fields``."""
    classes = list(_config_classes())
    assert MatchConfig in classes and LocalizationParams in classes
    unchecked = [c.__qualname__ for c in classes
                 if not getattr(c, "__checked__", False) and not hasattr(c, "replace")]
    assert unchecked == []


def test_derived_numbers_follow_their_source():
    assert PerceptionConfig().fov_deg == C.CAMERA_FOVX_DEG
    assert SensorSim().fov == pytest.approx(math.radians(C.CAMERA_FOVX_DEG))
    intr = camera.Intrinsics()
    assert (intr.width, intr.height) == (C.CAMERA_WIDTH, C.CAMERA_HEIGHT)
    assert intr.hfov == pytest.approx(math.radians(C.CAMERA_FOVX_DEG))
    assert intr.vfov == pytest.approx(math.radians(C.CAMERA_FOVY_DEG))
    assert bh.HEAD_PAN_LIMIT == pytest.approx(np.deg2rad(93.0))
    # The penalty area is the field's: a larger one takes in a point the default leaves out.
    point = np.array([-2.7 + 0.8, 0.7], np.float32)
    big = fieldlib.Field(penalty_depth=1.0, penalty_width=1.6)
    assert not bool(bh.in_own_penalty_area(point, fieldlib.DEFAULT_FIELD))
    assert bool(bh.in_own_penalty_area(point, big))


SOURCES = {"aibojax/robot/constants.py", "aibojax/field.py"}
RESTATED = {  # numbers that must come from their source, as literals anywhere else
    C.CAMERA_FOVX_DEG: "camera horizontal FOV", C.CAMERA_FOVY_DEG: "camera vertical FOV",
    round(float(C.HEAD_JOINT_RANGE[1, 1]), 2): "head pan limit (rad)",
    fieldlib.DEFAULT_FIELD.penalty_depth: "penalty area depth",
}


def _floats(x) -> list[float]:
    if isinstance(x, dict):
        return [v for item in x.values() for v in _floats(item)]
    if isinstance(x, list):
        return [v for item in x for v in _floats(item)]
    return [x] if isinstance(x, float) else []


def test_no_module_or_yaml_restates_a_source_number():
    found = []
    for path in sorted([*REPO.glob("aibojax/**/*.py"), *REPO.glob("eval/*.py"),
                        *REPO.glob("train/*.py")]):
        rel = str(path.relative_to(REPO))
        if rel in SOURCES:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and type(node.value) is float \
                    and node.value in RESTATED:
                found.append(f"{rel}:{node.lineno} {node.value} ({RESTATED[node.value]})")
    for path in sorted(REPO.glob("configs/*.yaml")):
        numbers = _floats(yaml.safe_load(path.read_text()))
        found += [f"{path.name}: {v} ({RESTATED[v]})" for v in numbers if v in RESTATED]
    assert found == []


@pytest.mark.parametrize("name", sorted(JOBS))
def test_resolved_config_loads_back(name, tmp_path):
    cls = _job(name)
    cfg = load_config(cls, REPO / "configs" / f"{name}.yaml")
    dump_config(cfg, tmp_path / "config.yaml")
    assert load_config(cls, tmp_path / "config.yaml") == cfg


def test_localization_cli_reports_a_bad_key(capsys):
    script = load_script("eval/eval_localization.py")
    status = script.main(["--config", str(REPO / "configs" / "localization.yaml"), "robots=0"])
    assert status == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: config key 'robots' = 0: must be > 0"], err
