"""Training wrappers: brax batching with randomization re-drawn at every reset.

brax's own ``AutoResetWrapper`` returns a finished world to its first state, so the
randomization drawn at the start would stay for the whole run. ``RandomizedAutoReset``
calls the env's ``reset`` with a fresh key instead (the walk env's reset costs no physics
step), so every episode meets a new world.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from brax.envs.base import Env, State, Wrapper
from brax.envs.wrappers.training import EpisodeWrapper, VmapWrapper


class RandomizedAutoReset(Wrapper):
    """Batched auto-reset through ``env.unwrapped.reset`` with a new key per episode."""

    def step(self, state: State, action: jax.Array) -> State:
        if "steps" in state.info:
            steps = jnp.where(state.done, 0, state.info["steps"])
            state.info.update(steps=steps)
        state = state.replace(done=jnp.zeros_like(state.done))
        state = self.env.step(state, action)
        keys = jax.vmap(lambda k: jax.random.split(k)[1])(state.info["rng"])
        fresh = jax.vmap(self.env.unwrapped.reset)(keys)

        def pick(new, old):
            done = jnp.reshape(state.done, state.done.shape + (1,) * (old.ndim - 1))
            return jnp.where(done > 0, new, old)

        info = dict(state.info)
        for k, v in fresh.info.items():
            info[k] = jax.tree.map(pick, v, state.info[k])
        return state.replace(
            pipeline_state=jax.tree.map(pick, fresh.pipeline_state, state.pipeline_state),
            obs=pick(fresh.obs, state.obs),
            info=info,
        )


def wrap_for_training(
    env: Env, episode_length: int = 1000, action_repeat: int = 1, randomization_fn=None
) -> Wrapper:
    """The ``wrap_env_fn`` for brax trainers: episodes, vmap, randomized auto-reset.

    Randomization lives in the env's own ``Randomization`` config, re-drawn per reset;
    brax's build-time ``randomization_fn`` is therefore refused.
    """
    if randomization_fn is not None:
        raise ValueError(
            "randomization_fn: the walk env re-draws its randomization at every reset; "
            "set WalkEnvConfig.randomization instead"
        )
    return RandomizedAutoReset(VmapWrapper(EpisodeWrapper(env, episode_length, action_repeat)))
