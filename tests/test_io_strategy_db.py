"""Team Strategy Database export: bit-exact round trip, a NumPy-only loader, and rejection
of corrupted, tampered or invalid files with errors naming the field."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aibojax.io.common import TableError, write_json_document
from aibojax.io.strategy_db import TSD_SCHEMA_VERSION, export_tsd, load_tsd
from aibojax.strategy import tsd


@pytest.fixture(scope="module")
def arrays():
    return tsd.to_arrays(tsd.build_tsd())


@pytest.fixture
def path(tmp_path, arrays):
    p = tmp_path / "tsd.json"
    export_tsd(p, arrays)
    return p


def test_round_trip_is_bit_exact_and_looks_up_the_same(path, arrays):
    loaded = load_tsd(path)
    assert set(loaded) == set(arrays)
    for name, value in arrays.items():
        assert loaded[name].dtype == value.dtype, name
        np.testing.assert_array_equal(loaded[name], value)
    back, orig = tsd.from_arrays(loaded), tsd.from_arrays(arrays)
    for args in ((-2, 19, 0.5), (0, 3.2, 0.1), (4, 11, 0.9)):
        assert [float(x) for x in tsd.lookup(back, *args)] == [
            float(x) for x in tsd.lookup(orig, *args)]


def test_loader_needs_no_jax(path):
    code = ("import sys; from aibojax.io.strategy_db import load_tsd; "
            f"t = load_tsd({str(path)!r}); assert 'jax' not in sys.modules, 'jax imported'; "
            "print(t['attack_level'].shape)")
    root = str(Path(__file__).resolve().parents[1])  # the package, installed or not
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [root] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)
    assert out.stdout.strip() == "(11, 41, 5)"


def test_tampered_and_truncated_files_are_rejected(path):
    doc = json.loads(path.read_text())
    doc["attack_level"][0][0][0] = 0.123  # edited without updating the checksum
    path.write_text(json.dumps(doc))
    with pytest.raises(TableError, match="checksum"):
        load_tsd(path)
    path.write_text(path.read_text()[:100])
    with pytest.raises(TableError, match="truncated"):
        load_tsd(path)


def _resigned(path, edit):
    """Rewrite the file with ``edit`` applied and a fresh checksum (a well-formed file
    with wrong contents, which only the field checks can catch)."""
    doc = json.loads(path.read_text())
    del doc["checksum"]
    edit(doc)
    write_json_document(path, doc)


@pytest.mark.parametrize("edit,field", [
    (lambda d: d.update(format="aibojax.walk_table"), "'format'"),
    (lambda d: d.update(schema_version=TSD_SCHEMA_VERSION + 1), "'schema_version'"),
    (lambda d: d.pop("slot_roles"), "'slot_roles' is missing"),
    (lambda d: d.update(level="high"), "'level' is not a numeric array"),
    (lambda d: d["attack_level"][3][2].__setitem__(1, 1.5), r"'attack_level'.*\[0, 1\]"),
    (lambda d: d["slot_roles"][0].__setitem__(2, 3), "'slot_roles'.*outside"),
    (lambda d: d["level"][0][0].__setitem__(0, 0.5), "'level' must hold integers"),
    (lambda d: d["minutes"].__setitem__(4, 7.0), "'minutes' must be uniform"),
    (lambda d: d["ball_follow"].pop(), "'ball_follow' has shape"),
])
def test_well_formed_files_with_bad_fields_are_rejected(path, edit, field):
    _resigned(path, edit)
    with pytest.raises(TableError, match=field):
        load_tsd(path)


def test_export_rejects_bad_arrays_and_keeps_the_old_file(path, arrays):
    before = path.read_bytes()
    bad = dict(arrays, level=arrays["level"] + 7)
    with pytest.raises(TableError, match="'level'"):
        export_tsd(path, bad)
    bad = dict(arrays, formations=arrays["formations"][:, :3])
    with pytest.raises(TableError, match="'formations'"):
        export_tsd(path, bad)
    bad = dict(arrays, minutes=arrays["minutes"][::-1])
    with pytest.raises(TableError, match="'minutes'"):
        export_tsd(path, bad)
    bad = dict(arrays, attack_level=np.where(arrays["attack_level"] > 0.5, np.nan,
                                             arrays["attack_level"]))
    with pytest.raises(TableError, match="'attack_level' must be finite"):
        export_tsd(path, bad)
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == ["tsd.json"]  # no temporary left
