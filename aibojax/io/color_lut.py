"""The colour-classification LUT: raw 128^3 uint8 cells plus a checksummed JSON header.

``<name>.bin``: 128 * 128 * 128 bytes, C order, indexed (Y >> 1, Cb >> 1, Cr >> 1), each a
class id 0..8 (``classes`` lists the names in id order; the last is unknown).
``<name>.json``: ``format`` = "aibojax.color_lut", ``schema_version`` = 1, ``shape``,
``classes``, ``data_file`` (the .bin name, beside the header), ``data_sha256``, free
``meta`` (margin, class centres and weights), and the header ``checksum``.
Readers need NumPy and the standard library only.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from aibojax.io.common import (
    TableError,
    atomic_write_bytes,
    read_json_document,
    sha256_hex,
    write_json_document,
)

FORMAT = "aibojax.color_lut"
SCHEMA_VERSION = 1
SHAPE = [128, 128, 128]
CLASSES = ["green", "white", "orange", "yellow", "sky_blue", "pink", "red", "dark_blue", "unknown"]


def write_color_lut(header_path: str | os.PathLike, lut: np.ndarray, meta: dict) -> dict:
    """Write ``lut`` (128, 128, 128) uint8 and its header atomically (data first)."""
    lut = np.asarray(lut)
    if lut.shape != tuple(SHAPE) or lut.dtype != np.uint8:
        raise TableError(f"color LUT: expected shape {SHAPE} uint8, got {lut.shape} {lut.dtype}")
    if lut.max() >= len(CLASSES):
        raise TableError(f"color LUT: class id {int(lut.max())} outside 0..{len(CLASSES) - 1}")
    header_path = Path(header_path)
    data = np.ascontiguousarray(lut).tobytes()
    data_path = header_path.with_suffix(".bin")
    atomic_write_bytes(data_path, data)
    doc = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "shape": SHAPE,
        "classes": CLASSES,
        "data_file": data_path.name,
        "data_sha256": sha256_hex(data),
        "meta": meta,
    }
    return write_json_document(header_path, doc)


def read_color_lut(header_path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Load and validate; returns the (128, 128, 128) uint8 LUT and the header."""
    header_path = Path(header_path)
    doc = read_json_document(header_path, FORMAT, SCHEMA_VERSION)
    for key, want in (("shape", SHAPE), ("classes", CLASSES)):
        if doc.get(key) != want:
            raise TableError(f"{header_path}: field '{key}' is {doc.get(key)!r}, expected {want}")
    name = doc.get("data_file")
    if not isinstance(name, str) or Path(name).name != name:
        raise TableError(f"{header_path}: field 'data_file' must be a plain file name")
    try:
        data = (header_path.parent / name).read_bytes()
    except FileNotFoundError:
        raise TableError(
            f"{header_path}: field 'data_file' names {name}, which is missing"
        ) from None
    if len(data) != int(np.prod(SHAPE)):
        raise TableError(
            f"{header_path.parent / name}: {len(data)} bytes, expected {int(np.prod(SHAPE))}"
        )
    if sha256_hex(data) != doc.get("data_sha256"):
        raise TableError(f"{header_path}: field 'data_sha256' does not match {name}")
    lut = np.frombuffer(data, dtype=np.uint8).reshape(SHAPE)
    if lut.max() >= len(CLASSES):
        raise TableError(f"{name}: class id {int(lut.max())} outside 0..{len(CLASSES) - 1}")
    return lut, doc
