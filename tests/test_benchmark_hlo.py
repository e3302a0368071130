"""The benchmarks' counts of an optimized program (``benchmark.hlo_op_counts``), on
programs whose sorts, loops and chains of dependent ops are known."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aibojax.benchmark import hlo_op_counts


def _counts(fn, *args):
    return hlo_op_counts(jax.jit(fn).lower(*args).compile().as_text())


def test_hlo_op_counts_see_sorts_loops_and_dependent_chains():
    x = jnp.linspace(0.0, 1.0, 64)

    def loop(v):
        return jax.lax.fori_loop(0, jnp.int32(v[0] * 0 + 3), lambda i, a: jnp.sin(a), v)

    looped = _counts(lambda v: jnp.sort(loop(v)) * 2.0, x)
    assert looped["sort"] == 1 and looped["while"] == 1
    assert looped["depth"] >= 2 and looped["ops"] >= looped["depth"]

    def chain(v, n):  # n reductions, each needing the one before
        for _ in range(n):
            v = v - jnp.max(v) * 0.5
        return v

    short, long = _counts(lambda v: chain(v, 1), x), _counts(lambda v: chain(v, 6), x)
    assert short["sort"] == 0 and short["while"] == 0
    assert long["depth"] > short["depth"]
