"""Shared pieces of every exported table format: atomic writes, checksums, header checks.

Every exported table is a JSON document (or a JSON header beside a raw array file) with
``format``, ``schema_version`` and ``checksum`` fields. The checksum is the SHA-256 of
the canonical JSON of the document without its ``checksum`` field (``sort_keys``,
compact separators), so a loader can recompute it with the standard library alone.
Loaders use NumPy and the standard library only, so they run on the robot side.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any


class TableError(ValueError):
    """An exported table is corrupted, truncated, of the wrong format or version."""


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# Read once, at import: reading the umask means setting it for a moment, which would race
# with any thread (a checkpoint writer, say) that creates a file meanwhile.
_UMASK = _read_umask()


def temp_file_beside(path: str | os.PathLike, suffix: str = ".tmp") -> str:
    """Create an empty hidden temp file in ``path``'s folder (made if missing) and return
    its name, which ends in ``suffix`` (writers that pick a format by the extension want
    one); ``publish`` renames it over ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    return tmp


def publish(tmp: str | os.PathLike, path: str | os.PathLike) -> None:
    """Give the temp file ``tmp`` the mode an ordinary new file would have (0666 less the
    umask; ``mkstemp`` makes it 0600) and rename it over ``path`` in one step."""
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, path)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one."""
    tmp = temp_file_beside(path)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_figure(path: str | os.PathLike, fig: Any, dpi: int = 110, **savefig) -> None:
    """Save a matplotlib figure as PNG through ``atomic_write_bytes``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, **savefig)
    atomic_write_bytes(path, buf.getvalue())


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def canonical_json(obj: Any) -> bytes:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False).encode()


def document_checksum(doc: dict) -> str:
    """SHA-256 of the canonical JSON of ``doc`` without its ``checksum`` key."""
    return sha256_hex(canonical_json({k: v for k, v in doc.items() if k != "checksum"}))


def write_json_document(path: str | os.PathLike, doc: dict) -> dict:
    """Add the checksum to ``doc`` and write it atomically; returns the written document."""
    doc = dict(doc)
    doc["checksum"] = document_checksum(doc)
    atomic_write_text(path, json.dumps(doc, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return doc


def read_json_document(path: str | os.PathLike, fmt: str, schema_version: int) -> dict:
    """Read a JSON table, checking format name, schema version and checksum.

    Raises ``TableError`` naming the file and the field that is wrong.
    """
    path = Path(path)

    def no_constants(name: str):
        # Tables are written with allow_nan=False: NaN or Infinity means a tampered file.
        raise TableError(f"{path}: holds the non-finite number {name}, which tables never contain")

    try:
        doc = json.loads(path.read_text(encoding="utf-8"), parse_constant=no_constants)
    except FileNotFoundError:
        raise
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise TableError(f"{path}: not valid JSON (truncated or corrupted?): {e}") from None
    if not isinstance(doc, dict):
        raise TableError(f"{path}: top level must be an object, got {type(doc).__name__}")
    check_header(doc, path, fmt, schema_version)
    if doc.get("checksum") != document_checksum(doc):
        raise TableError(f"{path}: checksum mismatch: the file was modified or corrupted")
    return doc


def check_header(doc: dict, path: Any, fmt: str, schema_version: int) -> None:
    """Check the ``format`` and ``schema_version`` fields of a table header."""
    if doc.get("format") != fmt:
        raise TableError(f"{path}: field 'format' is {doc.get('format')!r}, expected {fmt!r}")
    if doc.get("schema_version") != schema_version:
        raise TableError(
            f"{path}: field 'schema_version' is {doc.get('schema_version')!r}, "
            f"this loader reads {schema_version}"
        )


def write_npz_with_header(path: str | os.PathLike, arrays: dict, header: dict) -> None:
    """Write ``arrays`` {name: array} and ``header`` (a JSON-able dict, stored as the
    UTF-8 bytes of the array ``header``) atomically to ``path`` as a compressed .npz."""
    import numpy as np

    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays,
                        header=np.frombuffer(json.dumps(header).encode(), np.uint8))
    atomic_write_bytes(path, buf.getvalue())


def read_npz(path: str | os.PathLike, what: str = "recording") -> dict:
    """{name: array} of an .npz file, read without pickles; ``TableError`` naming the
    file when it is not one (``what`` says what was expected)."""
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (ValueError, OSError) as e:
        raise TableError(f"{path}: not a {what} .npz file: {e}") from None


def pop_json_header(data: dict, path: Any) -> dict:
    """Remove and decode the ``header`` array that ``write_npz_with_header`` stores;
    ``TableError`` when it is missing or not JSON."""
    if "header" not in data:
        raise TableError(f"{path}: field 'header' is missing")
    try:
        return json.loads(data.pop("header").tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise TableError(f"{path}: field 'header' is not JSON: {e}") from None
