"""Small shared pieces of the benchmark scripts (``eval/bench_*.py``): what machine ran
them, reading their batch sizes, timing a compiled call, printing the table and writing
the JSON report."""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import jax

from aibojax.io.common import atomic_write_text


def batch_sizes(text: str) -> list[int]:
    """An argparse ``type``: "1,1024,4096" -> [1, 1024, 4096], each at least 1 (a bad
    list is a one-line usage error naming the text)."""
    try:
        sizes = [int(s) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: must be comma-separated integers") from None
    if min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: batch sizes must be >= 1")
    return sizes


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
    compiled, compile_s = compile_aot(fn, *args)
    best_s, out = time_compiled(compiled, *args, repeats=repeats)
    return compile_s, best_s, out


def compile_aot(fn: Callable, *args) -> tuple[Any, float]:
    """(``jax.jit(fn)`` compiled ahead of time for ``args``, compile seconds)."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    return compiled, time.perf_counter() - t0


def time_compiled(compiled: Callable, *args, repeats: int = 2) -> tuple[float, Any]:
    """(best seconds of ``repeats`` runs of a compiled call, last output)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
    return best, out


def xla_cost(compiled) -> dict[str, float]:
    """XLA's cost analysis of a compiled call: {"flops", "bytes"} (bytes accessed). XLA
    counts the body of a loop once, whatever its trip count."""
    cost = compiled.cost_analysis()
    cost = (cost[0] if isinstance(cost, list) else cost) or {}  # a list per device in older JAX
    return {"flops": float(cost.get("flops", 0.0)),
            "bytes": float(cost.get("bytes accessed", 0.0))}


# Instructions that move no data: no kernel of their own on any backend.
_FREE_OPS = frozenset({"parameter", "constant", "get-tuple-element", "tuple", "bitcast"})
_COUNTED_OPS = ("fusion", "while", "sort", "gather", "scatter", "dynamic-slice",
                "dynamic-update-slice", "custom-call")
_INSTRUCTION = re.compile(r"^\s+(?:ROOT\s+)?%?([\w.\-]+) = (.*)$")
_COMPUTATION = re.compile(r"^(ENTRY\s+)?%?([\w.\-]+) .*\{$")
_LAUNCHED = re.compile(r"(?:body|condition|to_apply|true_computation|false_computation)"
                       r"=%?([\w.\-]+)|branch_computations=\{([^}]*)\}")


def _after_shape(rhs: str) -> str:
    """An HLO instruction's right-hand side ``shape opcode(operands)...`` without its
    shape (an array type, or a tuple type in parentheses)."""
    if rhs.startswith("("):  # a tuple shape: skip to its closing parenthesis
        depth = 0
        for k, ch in enumerate(rhs):
            depth += {"(": 1, ")": -1}.get(ch, 0)
            if depth == 0:
                return rhs[k + 1:].strip()
    return rhs.split(" ", 1)[1].strip()


def _opcode(rhs: str) -> str:
    """The opcode of an HLO instruction's right-hand side."""
    return _after_shape(rhs).split("(", 1)[0]


def _operands(rhs: str) -> list[str]:
    """The instruction names an HLO instruction's right-hand side reads."""
    return re.findall(r"%([\w.\-]+)", _after_shape(rhs).partition("(")[2].split(")", 1)[0])


def hlo_op_counts(hlo_text: str) -> dict[str, int]:
    """Counts in an optimized HLO module (``compiled.as_text()``): ``ops``, the
    instructions that run as kernels of their own (those of the entry computation and of
    the loop bodies, conditions, branches and calls it reaches, a fusion counting once;
    on a GPU each is a launch), and every ``fusion``, ``while``, ``sort``, ``gather``,
    ``scatter``, ``dynamic-slice``, ``dynamic-update-slice`` and ``custom-call``
    anywhere, fused ones included; and ``depth``, the longest chain of kernels of the
    entry computation each waiting on the one before (a loop counting once): what a
    batch too small to fill the device pays."""
    bodies: dict[str, list[tuple[str, str]]] = {}
    entry, name = None, None
    for line in hlo_text.splitlines():
        head = _COMPUTATION.match(line)
        if head and " = " not in line:
            name = head.group(2)
            bodies[name] = []
            entry = name if head.group(1) else entry
        elif name is not None and (inst := _INSTRUCTION.match(line)):
            bodies[name].append(inst.groups())
    counts = dict.fromkeys(("ops", *_COUNTED_OPS), 0)
    chain: dict[str, int] = {}
    for inst, rhs in bodies.get(entry, []):
        chain[inst] = (max((chain.get(a, 0) for a in _operands(rhs)), default=0)
                       + (_opcode(rhs) not in _FREE_OPS))
    counts["depth"] = max(chain.values(), default=0)
    for insts in bodies.values():
        for _, rhs in insts:
            op = _opcode(rhs)
            if op in counts:
                counts[op] += 1
    # Walk what the entry launches; reduce and sort comparators are called through
    # to_apply too, but from inside a kernel: only call, while and conditional recurse.
    todo, seen = [entry], set()
    while todo:
        comp = todo.pop()
        if comp in seen or comp not in bodies:
            continue
        seen.add(comp)
        for _, rhs in bodies[comp]:
            op = _opcode(rhs)
            if op in _FREE_OPS:
                continue
            counts["ops"] += op not in ("call", "while", "conditional")
            if op in ("call", "while", "conditional"):
                for single, many in _LAUNCHED.findall(rhs):
                    todo += [single] if single else [c.strip().lstrip("%")
                                                     for c in many.split(",")]
    return counts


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
