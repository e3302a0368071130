"""Colour LUT export: bit-exact round trip, and clear rejection of corrupted, truncated,
mismatched and malformed files (NumPy only, no JAX)."""

import json

import numpy as np
import pytest

from aibojax.io import color_lut
from aibojax.io.color_lut import read_color_lut, write_color_lut
from aibojax.io.common import TableError, write_json_document


def _lut(seed: int) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 9, color_lut.SHAPE, dtype=np.uint8)


@pytest.fixture
def written(tmp_path):
    lut = _lut(0)
    path = tmp_path / "lut.json"
    write_color_lut(path, lut, {"margin": 0.05})
    return lut, path, tmp_path / "lut.bin"


def resign(path, **changes):
    """Rewrite the header with changed fields and a valid checksum."""
    doc = json.loads(path.read_text())
    doc.update(changes)
    del doc["checksum"]
    write_json_document(path, doc)


def test_round_trip_is_bit_exact(written):
    lut, path, data = written
    back, header = read_color_lut(path)
    assert back.dtype == np.uint8 and back.shape == (128, 128, 128)
    assert back.tobytes() == lut.tobytes() == data.read_bytes()
    assert header["classes"] == color_lut.CLASSES and header["meta"] == {"margin": 0.05}
    assert header["data_file"] == "lut.bin"


def test_corrupted_and_truncated_data_are_rejected(written):
    _, path, data = written
    raw = bytearray(data.read_bytes())
    raw[777] ^= 0x01
    data.write_bytes(bytes(raw))
    with pytest.raises(TableError, match="data_sha256"):
        read_color_lut(path)
    data.write_bytes(bytes(raw[:-10]))
    with pytest.raises(TableError, match=r"2097142 bytes, expected 2097152"):
        read_color_lut(path)
    data.unlink()
    with pytest.raises(TableError, match="data_file.*missing"):
        read_color_lut(path)


def test_header_from_another_lut_is_rejected(written, tmp_path):
    _, path, data = written
    write_color_lut(tmp_path / "other.json", _lut(1), {})
    data.write_bytes((tmp_path / "other.bin").read_bytes())  # same size, other cells
    with pytest.raises(TableError, match="data_sha256"):
        read_color_lut(path)


def test_corrupted_or_truncated_header_is_rejected(written):
    _, path, _ = written
    text = path.read_text()
    path.write_text(text.replace('"margin": 0.05', '"margin": 0.5'))
    with pytest.raises(TableError, match="checksum mismatch"):
        read_color_lut(path)
    path.write_text(text[: len(text) // 2])
    with pytest.raises(TableError, match="not valid JSON"):
        read_color_lut(path)


@pytest.mark.parametrize(
    "changes,field",
    [
        ({"format": "aibojax.walk_table"}, "format"),
        ({"schema_version": 2}, "schema_version"),
        ({"shape": [64, 128, 128]}, "shape"),
        ({"classes": color_lut.CLASSES[:-1]}, "classes"),
        ({"data_file": "../lut.bin"}, "data_file"),
        ({"data_file": 3}, "data_file"),
    ],
)
def test_mismatched_header_fields_are_named(written, changes, field):
    _, path, _ = written
    resign(path, **changes)
    with pytest.raises(TableError, match=f"field '{field}'"):
        read_color_lut(path)


def test_class_ids_out_of_range_are_rejected(written):
    _, path, data = written
    bad = _lut(2)
    bad[5, 6, 7] = 9
    data.write_bytes(bad.tobytes())
    from aibojax.io.common import sha256_hex

    resign(path, data_sha256=sha256_hex(bad.tobytes()))
    with pytest.raises(TableError, match="class id 9"):
        read_color_lut(path)


def test_writer_validates_and_leaves_old_files_on_failure(written):
    lut, path, data = written
    before = (path.read_bytes(), data.read_bytes())
    for bad, match in [
        (np.zeros((64, 128, 128), np.uint8), "shape"),
        (lut.astype(np.int32), "uint8"),
        (np.full(color_lut.SHAPE, 12, np.uint8), "class id 12"),
    ]:
        with pytest.raises(TableError, match=match):
            write_color_lut(path, bad, {})
    assert (path.read_bytes(), data.read_bytes()) == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["lut.bin", "lut.json"]
