"""The physics match on MJX (``PhysicsMatch.run_batch``: one jitted program, the frame
loop a ``lax.fori_loop``) plays the same match as the C MuJoCo path (``run_mujoco``) for
the same keys: the referee's book exactly, ball, robot poses and commands within a
tolerance, over the first 12 frames (0.38 s) of a 1v1 match whose half time (at 0.16 s)
puts everybody back at the kick-off places. Only a short stretch: the paths drift apart
(float32 MJX against float64 C MuJoCo, MJX's culled pair list and one-island solver
against C's islands, the solver's warm start), and once a drift flips a decision of the
robots' tick (a ball seen or not) the matches go separate ways.

Compiling both paths' robot tick and the MJX physics step takes minutes of CPU, so the
test runs only with ``AIBOJAX_SLOW_TESTS=1``."""

import os
import time

import jax
import numpy as np
import pytest

from aibojax.match import physics as ph
from aibojax.strategy import player as pl

SLOW = pytest.mark.skipif(not os.environ.get("AIBOJAX_SLOW_TESTS"),
                          reason="compiles for minutes; AIBOJAX_SLOW_TESTS=1 runs it")
FRAMES = 12  # camera frames of 32 ms compared


@pytest.fixture
def compilation_cache():
    """The persistent compilation cache of the slow tests (as ``tests/test_scaling.py``),
    for this test only."""
    # JAX decides once per process whether it uses the cache: reset that decision.
    from jax._src import compilation_cache as cc

    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", os.path.join(
        os.path.expanduser("~"), ".cache", "aibojax", "jax-tests"))
    cc.reset_cache()
    yield
    jax.config.update("jax_compilation_cache_dir", before)
    cc.reset_cache()


@SLOW
def test_mjx_path_plays_the_c_mujoco_match(compilation_cache):
    match = ph.PhysicsMatch(ph.PhysicsMatchConfig(per_side=1, half_seconds=0.16,
                                                  localization="oracle", physics="scene_cg"))
    fuzzy = pl.named_strategy("fuzzy_tsd")
    params = jax.tree.map(lambda x: x[None], match.params(fuzzy, fuzzy, seed=3))
    keys = jax.random.split(jax.random.key(5), 1)
    t0 = time.perf_counter()
    run = jax.jit(lambda k, p: match.run_batch(jax.vmap(match.init)(k, p), p, FRAMES, 1))
    ms, rec = run(keys, params)
    ms, rec = jax.tree.map(np.asarray, (ms.ref, rec))
    print(f"MJX: compile and run {time.perf_counter() - t0:.0f} s")
    t0 = time.perf_counter()
    ref, crec = ph.run_mujoco(match, keys, params, frames=FRAMES, replay_every=1,
                              progress=False)
    print(f"C MuJoCo: compile and run {time.perf_counter() - t0:.0f} s")
    crec = {k: v[0] for k, v in crec.items()}
    for k in ("pose", "ball", "command"):
        print(k, np.abs(rec[k] - crec[k]).reshape(FRAMES, -1).max(axis=1).round(4).tolist())
    for a, b in zip(jax.tree.leaves(ms), jax.tree.leaves(ref), strict=True):
        np.testing.assert_array_equal(a[0], b[0])
    # half time at frame 5 (0.16 s): both restart from the kick-off places
    assert int(ref.half[0]) == 1
    np.testing.assert_array_equal(rec["half"], crec["half"])
    # Measured (2026-12-16, later): poses within 9 mm and 9 mrad, the ball within 0.7 mm;
    # walk direction within 0.010 rad, speed equal, turn up to 0.091 apart. The turn is
    # no measure of the physics: in C MuJoCo alone it differs by 0.145 between the ticks
    # of frames 5 and 10, whose physics states are mirror images agreeing to 0.1 mm and
    # 0.1 mrad (the half time puts the robots back at the kick-off places, ends changed;
    # the beliefs differ by the frames before, the images by the goal colours). A
    # tolerance on it would have to exceed that, so the turn is left out; direction,
    # speed, kicks and roles are compared.
    np.testing.assert_allclose(rec["pose"][..., :2], crec["pose"][..., :2], atol=0.01)
    np.testing.assert_allclose(rec["pose"][..., 2], crec["pose"][..., 2], atol=0.03)
    np.testing.assert_allclose(rec["ball"], crec["ball"], atol=0.005)
    np.testing.assert_allclose(rec["command"][..., :2], crec["command"][..., :2], atol=0.03)
    np.testing.assert_array_equal(rec["kick"], crec["kick"])
    np.testing.assert_array_equal(rec["role"], crec["role"])


def test_play_batches_names_an_unknown_path():
    with pytest.raises(ValueError, match="path 'gpu' unknown"):
        ph.play_batches(None, None, jax.random.key(0), 1, path="gpu")
