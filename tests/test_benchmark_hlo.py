"""The benchmarks' counts of an optimized program (``benchmark.hlo_op_counts``), on
programs whose sorts, loops and chains of dependent ops are known."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from aibojax.benchmark import hlo_op_counts, xla_cost
from aibojax.sim import stage_profile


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


def test_xla_cost_counts_a_matrix_product_and_the_stage_profile_scales_it():
    n = 64
    a = jnp.ones((n, n), jnp.float32)
    compiled = jax.jit(lambda x: x @ x).lower(a).compile()
    cost = xla_cost(compiled)
    assert cost["flops"] == 2 * n**3  # n^2 dot products of n multiply-adds
    assert cost["bytes"] >= 3 * n * n * 4  # two operands read (one buffer here), one written
    # A stage run 3 times a frame over a batch of 4 "robots": its per-frame cost is 3 of its
    # program's, spread over the robots; a stage given its cost keeps it.
    batch = jnp.ones((4, n, n), jnp.float32)
    stages = {"motion": (lambda x: x @ x, (batch,), 3), "physics": (jnp.sin, (batch,), 1)}
    rows = {r["stage"]: r for r in stage_profile.profile(
        stages, 4, {"physics": {"flops": 8e6, "bytes": 4e6}}, rounds=1,
        progress=lambda _: None)}
    assert rows["motion"]["mflop_per_robot"] == 3 * 2 * n**3 / 1e6
    assert rows["physics"]["mflop_per_robot"] == 2.0 and rows["physics"]["mbyte_per_robot"] == 1.0
    assert rows["motion"]["us_per_robot"] > 0 and rows["motion"]["ops"] >= 1
