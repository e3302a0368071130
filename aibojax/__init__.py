"""aibojax: batched JAX/MJX simulation and learning for four-legged robot soccer."""

from gymnasium.envs.registration import register as _register

__version__ = "0.1.0"

# Lazy entry point: gymnasium imports the env module only when the env is made.
_register(
    id="aibojax/Walk-v0",
    entry_point="aibojax.sim.gym_env:WalkGymEnv",
    max_episode_steps=1250,  # 10 s of 8 ms frames
)
