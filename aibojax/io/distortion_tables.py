"""Chromatic-distortion correction tables as a checksummed JSON document (NumPy only).

Document fields: ``format`` = "aibojax.distortion_tables", ``schema_version`` = 1,
``components`` = ["Y", "Cb", "Cr"], ``alpha`` and ``beta`` (3 floats each, per pixel^2),
``width``, ``height``, ``num_radii``, ``radius`` (height rows of width uint8 radius
indices) and ``actual`` (3 x num_radii x 256 uint8 corrected values), ``checksum``.
"""

from __future__ import annotations

import os

import numpy as np

from aibojax.io.common import TableError, read_json_document, write_json_document

FORMAT = "aibojax.distortion_tables"
SCHEMA_VERSION = 1
COMPONENTS = ["Y", "Cb", "Cr"]


def write_distortion_tables(
    path: str | os.PathLike, alpha, beta, radius: np.ndarray, actual: np.ndarray
) -> dict:
    """Write the tables atomically; returns the written document."""
    radius, actual = np.asarray(radius), np.asarray(actual)
    for key, v in (("alpha", alpha), ("beta", beta)):
        v = np.asarray(v, dtype=np.float64)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise TableError(f"{path}: field '{key}' must be 3 finite numbers, got {v.tolist()}")
    for key, a in (("radius", radius), ("actual", actual)):
        if a.dtype != np.uint8:
            raise TableError(f"{path}: field '{key}' must be uint8, got {a.dtype}")
    _check_arrays(
        path,
        radius,
        actual,
        radius.shape[1] if radius.ndim == 2 else 0,
        radius.shape[0] if radius.ndim == 2 else 0,
    )
    doc = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "components": COMPONENTS,
        "alpha": [float(a) for a in np.asarray(alpha)],
        "beta": [float(b) for b in np.asarray(beta)],
        "width": int(radius.shape[1]),
        "height": int(radius.shape[0]),
        "num_radii": int(actual.shape[1]),
        "radius": radius.astype(int).tolist(),
        "actual": actual.astype(int).tolist(),
    }
    return write_json_document(path, doc)


def read_distortion_tables(path: str | os.PathLike) -> dict:
    """Load and validate; returns dict with alpha (3,), beta (3,) float64,
    radius (H, W) uint8 and actual (3, num_radii, 256) uint8."""
    doc = read_json_document(path, FORMAT, SCHEMA_VERSION)
    if doc.get("components") != COMPONENTS:
        raise TableError(f"{path}: field 'components' is {doc.get('components')!r}")
    out = {}
    for key in ("alpha", "beta"):
        v = doc.get(key)
        numbers = isinstance(v, list) and all(_is_number(x) for x in v)
        if not numbers or len(v) != 3 or not np.all(np.isfinite(v)):
            raise TableError(f"{path}: field '{key}' must be 3 finite numbers, got {v!r}")
        out[key] = np.asarray(v, np.float64)
    for key in ("width", "height", "num_radii"):
        if not _is_number(doc.get(key)) or not isinstance(doc[key], int) or doc[key] <= 0:
            raise TableError(f"{path}: field '{key}' must be a positive integer")
    radius, actual = (_uint8_array(path, doc, k) for k in ("radius", "actual"))
    _check_arrays(path, radius, actual, doc["width"], doc["height"])
    if actual.shape[1] != doc["num_radii"]:
        raise TableError(
            f"{path}: field 'actual' has {actual.shape[1]} rows, num_radii is {doc['num_radii']}"
        )
    out.update(radius=radius, actual=actual)
    return out


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _uint8_array(path, doc: dict, key: str) -> np.ndarray:
    try:
        a = np.asarray(doc.get(key))
    except (TypeError, ValueError):
        a = None  # ragged nesting
    if a is None or a.dtype.kind not in "iu":
        raise TableError(f"{path}: field '{key}' is not a rectangular integer array")
    if a.size and (a.min() < 0 or a.max() > 255):
        raise TableError(f"{path}: field '{key}' has values outside 0..255")
    return a.astype(np.uint8)


def _check_arrays(path, radius: np.ndarray, actual: np.ndarray, width: int, height: int):
    if radius.shape != (height, width) or radius.size == 0:
        raise TableError(
            f"{path}: field 'radius' has shape {radius.shape}, expected ({height}, {width})"
        )
    if actual.ndim != 3 or actual.shape[0] != 3 or actual.shape[2] != 256:
        raise TableError(
            f"{path}: field 'actual' has shape {actual.shape}, expected (3, num_radii, 256)"
        )
    if radius.max() >= actual.shape[1]:
        raise TableError(f"{path}: field 'radius' indexes past num_radii={actual.shape[1]}")
