"""gymnasium wrapper of the walk env: ``gymnasium.make("aibojax/Walk-v0")`` after
``import aibojax``.

One world on the CPU: the physics is C MuJoCo (much faster than MJX for a single world),
the controller, observation and reward are the JAX env's own functions
(``WalkEnv.control`` and ``WalkEnv.outcome``), so both paths train on the same task.
Observations and actions are float32 NumPy arrays. ``render_mode="rgb_array"`` draws
the robot with ``mujoco.Renderer`` (offscreen GL: EGL or OSMesa through ``MUJOCO_GL``).
"""

from __future__ import annotations

import gymnasium as gym
import jax
import jax.numpy as jnp
import mujoco
import numpy as np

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
        self._control = jax.jit(self.env.control)
        self._outcome = jax.jit(self.env.outcome)
        self._model = self._data = self._info = None
        self._renderer = None

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        state = self._reset(jax.random.key(int(self.np_random.integers(2**31))))
        self._info = state.info
        self._model = self.env.world.mj_model_for(jax.tree.map(np.asarray, state.info["world"]))
        self._data = mujoco.MjData(self._model)
        self._data.qpos[:] = np.asarray(state.pipeline_state.qpos)
        self._data.ctrl[:] = self.env.world.stand_ctrl
        mujoco.mj_forward(self._model, self._data)
        return np.asarray(state.obs, np.float32), {}

    def step(self, action):
        action = np.asarray(action, np.float32)
        if action.shape != self.action_space.shape:
            raise ValueError(
                f"action must have shape {self.action_space.shape}, got {action.shape}")
        ctrl, period = self._control(jnp.asarray(action), jnp.asarray(self._data.ctrl), self._info)
        self._data.ctrl[:] = np.asarray(ctrl)
        for _ in range(self.env.world.substeps):
            mujoco.mj_step(self._model, self._data)
        obs, reward, done, metrics, self._info, finite = self._outcome(
            jnp.asarray(self._data.qpos), jnp.asarray(self._data.qvel), jnp.asarray(action),
            self._info, period,
        )
        if not bool(finite):  # same policy as the MJX env: a standing robot, episode over
            mujoco.mj_resetDataKeyframe(self._model, self._data, self._model.key("stand").id)
        info = {k: float(v) for k, v in metrics.items()}
        return np.asarray(obs, np.float32), float(reward), bool(done), False, info

    def render(self):
        if self.render_mode != "rgb_array" or self._data is None:
            return None
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self._model, 240, 320)
        self._renderer.update_scene(self._data)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
