"""gymnasium wrapper of the walk env: ``gymnasium.make("aibojax/Walk-v0")``.

One world, stepped by the jitted JAX env; observations and actions are float32 NumPy
arrays. ``render_mode="rgb_array"`` draws the robot with ``mujoco.Renderer`` (needs an
offscreen GL: EGL or OSMesa through ``MUJOCO_GL``).
"""

from __future__ import annotations

import gymnasium as gym
import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from aibojax.motion.walk import LOWER, UPPER
from aibojax.sim.walk_env import OBS_SIZE, WalkEnv, WalkEnvConfig


class WalkGymEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, mode: str = "gait", render_mode: str | None = None, **config):
        self.env = WalkEnv(WalkEnvConfig(mode=mode, **config))
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS_SIZE,), np.float32)
        if mode == "gait":
            self.action_space = gym.spaces.Box(LOWER, UPPER, dtype=np.float32)
        else:
            self.action_space = gym.spaces.Box(-1.0, 1.0, (12,), np.float32)
        self._reset = jax.jit(self.env.reset)
        self._step = jax.jit(self.env.step)
        self._state = None
        self._renderer = None

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        key = jax.random.key(int(self.np_random.integers(2**31)))
        self._state = self._reset(key)
        return np.asarray(self._state.obs, np.float32), {}

    def step(self, action):
        action = np.asarray(action, np.float32)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        self._state = self._step(self._state, jnp.asarray(action))
        s = self._state
        info = {k: float(v) for k, v in s.metrics.items()}
        return np.asarray(s.obs, np.float32), float(s.reward), bool(s.done), False, info

    def render(self):
        if self.render_mode != "rgb_array" or self._state is None:
            return None
        model = self.env.world.mj_model
        if self._renderer is None:
            self._renderer = mujoco.Renderer(model, 240, 320)
        data = mjx.get_data(model, self._state.pipeline_state)
        mujoco.mj_forward(model, data)
        self._renderer.update_scene(data)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
