"""Skill tables: the shipped set loads; a round trip is exact; malformed tables are
rejected with an error naming the field."""

import json

import numpy as np
import pytest

from aibojax.io.common import TableError, document_checksum
from aibojax.io.skill_table import (
    JOINT_NAMES,
    SkillTable,
    load_skill_table,
    load_skill_tables,
    write_skill_table,
)
from aibojax.motion.controller import STAND_DEG
from aibojax.motion.skills import SKILL_NAMES, SKILLS_DIR


def test_shipped_tables_load_and_cover_every_skill():
    tables = load_skill_tables(SKILLS_DIR)
    assert set(SKILL_NAMES) <= set(tables)
    assert len(JOINT_NAMES) == 18
    for t in tables.values():
        assert t.joints_deg.shape == (len(t.times_s), 18) and t.duration > 0


def _table(**kw):
    base = dict(name="kick_test", kind="kick", interpolation="cosine",
                times_s=np.array([0.0, 0.25, 0.5]), joints_deg=np.tile(STAND_DEG, (3, 1)),
                description="test")
    base.update(kw)
    return SkillTable(**base)


def test_round_trip_is_exact(tmp_path):
    path = tmp_path / "kick_test.json"
    write_skill_table(path, _table())
    back = load_skill_table(path)
    np.testing.assert_array_equal(back.joints_deg, _table().joints_deg)
    np.testing.assert_array_equal(back.times_s, _table().times_s)
    assert back.interpolation == "cosine"


def _tamper(tmp_path, edit):
    path = tmp_path / "kick_test.json"
    doc = write_skill_table(path, _table())
    edit(doc)
    doc["checksum"] = document_checksum(doc)  # a well-formed file with a bad field
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize("field, edit", [
    ("times_s", lambda d: d.__setitem__("times_s", [0.0, 0.5, 0.25])),
    ("times_s", lambda d: d.__setitem__("times_s", [0.1, 0.2, 0.3])),
    ("joints_deg", lambda d: d["joints_deg"].pop()),
    ("joints_deg", lambda d: d["joints_deg"][1].__setitem__(0, 400.0)),
    ("kind", lambda d: d.__setitem__("kind", "dance")),
    ("interpolation", lambda d: d.__setitem__("interpolation", "spline")),
    ("joint_names", lambda d: d["joint_names"].reverse()),
    ("name", lambda d: d.__setitem__("name", "other")),
    ("description", lambda d: d.pop("description")),
    ("schema_version", lambda d: d.__setitem__("schema_version", 2)),
    ("hold_gait", lambda d: d.__setitem__("hold_gait", HOLD)),  # a kick holds no ball
])
def test_malformed_table_is_rejected_naming_the_field(tmp_path, field, edit):
    path = _tamper(tmp_path, edit)
    with pytest.raises(TableError, match=f"'{field}'"):
        load_skill_table(path)


HOLD = {"params": {"a_front": 0.02, "period": 0.5}, "irc_m": [0.2, 0.0]}


def test_grab_hold_gait_round_trips(tmp_path):
    path = tmp_path / "grab.json"
    write_skill_table(path, _table(name="grab", kind="grab", hold_gait=HOLD))
    assert load_skill_table(path).hold_gait == HOLD
    walking = {**HOLD, "walk_params": {"a_front": 0.01, "period": 0.4}}
    write_skill_table(path, _table(name="grab", kind="grab", hold_gait=walking))
    assert load_skill_table(path).hold_gait == walking


@pytest.mark.parametrize("field, gait", [
    ("hold_gait", {"params": HOLD["params"]}),
    ("hold_gait.params", {"params": {"a_front": "long"}, "irc_m": [0.2, 0.0]}),
    ("hold_gait.irc_m", {"params": HOLD["params"], "irc_m": [0.2]}),
    ("hold_gait.irc_m", {"params": HOLD["params"], "irc_m": [0.2, float("nan")]}),
    ("hold_gait.walk_params", {**HOLD, "walk_params": {"period": None}}),
    ("hold_gait.walk_params", {**HOLD, "walk_params": {}}),
    ("hold_gait", {**HOLD, "walk": HOLD["params"]}),
])
def test_malformed_hold_gait_is_rejected_naming_the_field(tmp_path, field, gait):
    with pytest.raises(TableError, match=f"'{field}'"):
        write_skill_table(tmp_path / "grab.json", _table(name="grab", kind="grab",
                                                          hold_gait=gait))


def test_hold_gait_of_other_parameters_is_rejected_naming_the_field():
    from aibojax.motion.skills import hold_gait_arrays
    with pytest.raises(ValueError, match="'hold_gait.params'"):
        hold_gait_arrays(_table(name="grab", kind="grab", hold_gait=HOLD))


def test_hold_walk_of_other_parameters_is_rejected_naming_the_field():
    from aibojax.motion.skills import hold_walk_array
    from aibojax.motion.walk import DEFAULT_VECTOR, PARAM_NAMES
    full = dict(zip(PARAM_NAMES, DEFAULT_VECTOR.tolist(), strict=True))
    grab = _table(name="grab", kind="grab", hold_gait={"params": full, "irc_m": [0.2, 0.0],
                                                        "walk_params": HOLD["params"]})
    with pytest.raises(ValueError, match="'hold_gait.walk_params'"):
        hold_walk_array(grab)


def test_tampered_checksum_is_rejected(tmp_path):
    path = tmp_path / "kick_test.json"
    write_skill_table(path, _table())
    path.write_text(path.read_text().replace("25.0", "26.0", 1))
    with pytest.raises(TableError, match="checksum"):
        load_skill_table(path)


def test_writer_rejects_out_of_range_joints(tmp_path):
    bad = _table()
    bad.joints_deg[2, 13] = 120.0  # pan beyond 93 degrees
    with pytest.raises(TableError, match="joint pan"):
        write_skill_table(tmp_path / "kick_test.json", bad)
