"""gymnasium: the registered env passes the env checker and walks like the MJX env."""

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

import aibojax  # noqa: F401  (registers aibojax/Walk-v0)
from aibojax.motion.walk import DEFAULT_VECTOR


def test_check_env_passes():
    env = gymnasium.make("aibojax/Walk-v0")
    check_env(env.unwrapped, skip_render_check=True)


def test_gait_walks_forward_and_joint_mode_works():
    env = gymnasium.make("aibojax/Walk-v0")
    obs, _ = env.reset(seed=0)
    for _ in range(250):
        obs, reward, terminated, truncated, info = env.step(DEFAULT_VECTOR)
        assert np.all(np.isfinite(obs)) and not terminated
    assert env.unwrapped._data.qpos[0] > 0.1  # about 0.12 m/s for 2 s
    joint = gymnasium.make("aibojax/Walk-v0", mode="joint")
    joint.reset(seed=1)
    obs, *_ = joint.step(np.zeros(12, np.float32))
    assert obs.shape == (39,)
