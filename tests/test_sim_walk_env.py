"""The walk env through brax's training wrappers, 512 worlds in one compiled step:
jit once, finite, walks, reward terms, NaN handling and randomized auto-reset.

All checks share one compiled program (MJX compiles slowly on CPU)."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax.motion.walk import DEFAULT_VECTOR
from aibojax.sim.walk_env import OBS_SIZE, WalkEnv, WalkEnvConfig
from aibojax.sim.wrappers import wrap_for_training

BATCH = 512
EPISODE = 64


@pytest.fixture(scope="module")
def rollout():
    env = wrap_for_training(WalkEnv(WalkEnvConfig(mode="gait")), episode_length=EPISODE)
    chex.clear_trace_counter()
    step = jax.jit(chex.assert_max_traces(env.step, n=1))
    state = jax.jit(env.reset)(jax.random.split(jax.random.key(0), BATCH))
    actions = jnp.tile(jnp.asarray(DEFAULT_VECTOR), (BATCH, 1))
    # World 0 turns non-finite at the first step.
    ps = state.pipeline_state
    bad = state.replace(pipeline_state=ps.replace(qvel=ps.qvel.at[0, 0].set(jnp.nan)))
    states = [state, step(bad, actions)]
    for _ in range(EPISODE):
        states.append(step(states[-1], actions))
    return env, states


def test_512_worlds_step_to_completion_finite(rollout):
    _, states = rollout
    last = states[-1]
    assert last.obs.shape == (BATCH, OBS_SIZE)
    chex.assert_tree_all_finite(last.pipeline_state.qpos)
    for s in states:
        chex.assert_tree_all_finite(s.obs)
        chex.assert_tree_all_finite(s.reward)


def test_walks_forward_with_logged_reward_terms(rollout):
    _, states = rollout
    before_reset = states[EPISODE - 1]  # 63 frames (0.5 s), the last before the reset
    x = np.asarray(before_reset.pipeline_state.qpos[1:, 0])
    assert np.median(x) > 0.02  # walked forward (C MuJoCo: 0.045 m after 60 frames)
    terms = [k for k in before_reset.metrics if k.startswith("reward/")]
    assert {"reward/forward", "reward/drift", "reward/yaw_rate", "reward/orientation",
            "reward/fall"} <= set(terms)
    total = sum(before_reset.metrics[k] for k in terms)
    np.testing.assert_allclose(np.asarray(total), np.asarray(before_reset.reward), atol=1e-5)


def test_nonfinite_world_is_ended_counted_and_isolated(rollout):
    _, states = rollout
    first = states[1]
    assert float(first.done[0]) == 1.0
    assert float(first.metrics["nonfinite"][0]) == 1.0
    assert float(first.reward[0]) == 0.0
    assert float(jnp.sum(first.metrics["nonfinite"])) == 1.0  # only world 0
    assert np.all(np.asarray(first.done[1:]) == 0.0)


def test_randomization_redrawn_at_every_reset(rollout):
    env, states = rollout
    start, ended, after = states[0], states[EPISODE], states[EPISODE + 1]
    assert np.all(np.asarray(ended.done[1:]) == 1.0)  # episode length reached
    assert np.all(np.asarray(after.info["steps"][1:]) == 1)
    before = np.asarray(start.info["world"].friction)[1:]
    now = np.asarray(after.info["world"].friction)[1:]
    assert np.all(before != now)
    np.testing.assert_allclose(np.asarray(after.pipeline_state.qpos[1:, 0]), 0.0, atol=0.01)
    with pytest.raises(ValueError, match="randomization_fn"):
        wrap_for_training(env.unwrapped, randomization_fn=lambda sys: (sys, None))
