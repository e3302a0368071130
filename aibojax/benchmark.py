"""Small shared pieces of the benchmark scripts (``eval/bench_*.py``): what machine ran
them, timing a compiled call, printing the table and writing the JSON report."""

from __future__ import annotations

import datetime
import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import jax

from aibojax.io.common import atomic_write_text


def machine() -> dict:
    """Where a benchmark ran: date, host, CPU count, JAX backend and device names."""
    return {
        "date": datetime.date.today().isoformat(),
        "host": platform.node(),
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "backend": jax.default_backend(),
        "devices": [d.device_kind for d in jax.devices()],
    }


def compile_and_time(fn: Callable, *args, repeats: int = 2) -> tuple[float, float, Any]:
    """AOT-compile ``jax.jit(fn)`` for ``args``, then run it ``repeats`` times.

    Returns (compile seconds, best run seconds, last output). Compile is kept apart so
    the run figure is the steady state.
    """
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    compile_s = time.perf_counter() - t0
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return compile_s, best, out


def print_table(rows: Sequence[dict], columns: Sequence[str]) -> None:
    """A plain aligned text table of ``columns`` of ``rows`` (floats to 4 significant)."""
    def cell(v):
        if isinstance(v, float):
            return f"{v:,.4g}" if abs(v) < 1e4 else f"{v:,.0f}"
        return str(v)

    text = [[cell(r.get(c, "")) for c in columns] for r in rows]
    widths = [max(len(c), *(len(t[i]) for t in text)) for i, c in enumerate(columns)]
    print("  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True)))
    for t in text:
        print("  ".join(v.rjust(w) for v, w in zip(t, widths, strict=True)))


def write_report(path: str | Path, name: str, rows: Sequence[dict], **extra) -> dict:
    """Write ``{"benchmark", "machine", "rows", ...extra}`` as JSON, atomically."""
    report = {"benchmark": name, "machine": machine(), "rows": list(rows), **extra}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(report, indent=1) + "\n")
    return report
