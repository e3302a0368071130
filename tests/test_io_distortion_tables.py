"""Distortion tables export: bit-exact round trip, and clear rejection of corrupted,
truncated, mismatched and malformed documents (NumPy only, no JAX)."""

import json

import numpy as np
import pytest
from test_io_color_lut import resign as _resign  # pytest puts tests/ on sys.path

from aibojax.io.common import TableError
from aibojax.io.distortion_tables import read_distortion_tables, write_distortion_tables

ALPHA = np.float32([-1.2e-5, -6.0e-6, -8.0e-6])
BETA = np.float32([1.0e-3, 9.0e-4, 1.2e-3])


def _tables(seed=0, num_radii=131):
    rng = np.random.default_rng(seed)
    radius = rng.integers(0, num_radii, (160, 208), dtype=np.uint8)
    actual = rng.integers(0, 256, (3, num_radii, 256), dtype=np.uint8)
    return radius, actual


@pytest.fixture
def written(tmp_path):
    radius, actual = _tables()
    path = tmp_path / "distortion.json"
    write_distortion_tables(path, ALPHA, BETA, radius, actual)
    return radius, actual, path


def test_round_trip_is_bit_exact(written):
    radius, actual, path = written
    back = read_distortion_tables(path)
    assert back["radius"].dtype == np.uint8 and back["actual"].dtype == np.uint8
    assert back["radius"].tobytes() == radius.tobytes()
    assert back["actual"].tobytes() == actual.tobytes()
    # float32 parameters survive JSON exactly.
    assert back["alpha"].astype(np.float32).tobytes() == ALPHA.tobytes()
    assert back["beta"].astype(np.float32).tobytes() == BETA.tobytes()


def test_corrupted_and_truncated_documents_are_rejected(written):
    _, _, path = written
    doc = json.loads(path.read_text())
    doc["actual"][1][2][3] = (doc["actual"][1][2][3] + 1) % 256
    path.write_text(json.dumps(doc))
    with pytest.raises(TableError, match="checksum mismatch"):
        read_distortion_tables(path)
    text = path.read_text()
    path.write_text(text[: len(text) - 1000])
    with pytest.raises(TableError, match="not valid JSON"):
        read_distortion_tables(path)
    path.write_text("[1, 2, 3]")
    with pytest.raises(TableError, match="top level"):
        read_distortion_tables(path)


@pytest.mark.parametrize(
    "changes,field",
    [
        ({"format": "aibojax.color_lut"}, "format"),
        ({"schema_version": 0}, "schema_version"),
        ({"components": ["Y", "Cr", "Cb"]}, "components"),
        ({"alpha": [1.0, 2.0]}, "alpha"),
        ({"beta": [1.0, "x", 2.0]}, "beta"),
        ({"beta": [1.0, True, 2.0]}, "beta"),
        ({"width": 200}, "radius"),
        ({"height": -1}, "height"),
        ({"num_radii": 130}, "actual"),
        ({"radius": [[1, 2], [3]]}, "radius"),
        ({"radius": [[0.5] * 208] * 160}, "radius"),
        ({"actual": [[[0] * 256] * 131] * 2}, "actual"),
    ],
)
def test_mismatched_fields_are_named(written, changes, field):
    _, _, path = written
    _resign(path, **changes)
    with pytest.raises(TableError, match=f"field '{field}'"):
        read_distortion_tables(path)


def test_values_outside_tables_are_rejected(written):
    radius, actual, path = written
    big = actual.astype(int)
    big[0, 0, 0] = 300
    _resign(path, actual=big.tolist())
    with pytest.raises(TableError, match="field 'actual' has values outside 0..255"):
        read_distortion_tables(path)
    small_radius, small_actual = _tables(num_radii=100)
    small_radius[0, 0] = 120  # radius index past the component tables
    _resign(path, radius=small_radius.tolist(), actual=small_actual.tolist(), num_radii=100)
    with pytest.raises(TableError, match="num_radii=100"):
        read_distortion_tables(path)


def test_writer_validates_and_leaves_the_old_file(written):
    radius, actual, path = written
    before = path.read_bytes()
    for args, field in [
        ((ALPHA, BETA, radius, actual[:2]), "actual"),
        ((ALPHA, BETA, radius[0], actual), "radius"),
        ((ALPHA, BETA, radius, actual[:, :100]), "radius"),
        ((ALPHA[:2], BETA, radius, actual), "alpha"),
        ((ALPHA, np.array([np.nan, 0, 0]), radius, actual), "beta"),
        ((ALPHA, BETA, radius.astype(np.int32), actual), "radius"),
    ]:
        with pytest.raises(TableError, match=f"field '{field}'"):
            write_distortion_tables(path, *args)
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == ["distortion.json"]
