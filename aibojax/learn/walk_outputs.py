"""Pictures of a walk-learning run: the learning curve (PNG) and a video of the walk (mp4)."""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

from aibojax.io.common import atomic_write_figure
from aibojax.motion.walk import WalkCommand
from aibojax.robot import constants as C

VIDEO_FPS = 25
VIDEO_SIZE = (240, 320)  # height, width in pixels


def plot_learning_curve(history: list[dict], path: str | Path) -> None:
    """Score and speed of the current policy against iteration, one line per cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    for label in dict.fromkeys(r["label"] for r in history):
        rows = [r for r in history if r["label"] == label]
        its = [r["iteration"] for r in rows]
        axes[0].plot(its, [r["score"] for r in rows], label=label)
        axes[1].plot(its, [r["term_speed"] for r in rows], label=label)
    axes[0].set(xlabel="iteration", ylabel="fitness (m/s equivalent)", title="score")
    axes[1].set(xlabel="iteration", ylabel="m/s along Theta", title="speed")
    axes[1].legend(fontsize=7, ncol=2)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    atomic_write_figure(path, fig)
    plt.close(fig)


def write_video(world, params: np.ndarray, cells, cell: int, seconds: float,
                path: str | Path) -> str | None:
    """Render ``seconds`` of the (D,) gait of ``cell`` in the nominal world with
    ``mujoco.Renderer`` and a camera tracking the torso; returns the path, or None with a
    warning where no offscreen GL context can be made."""
    import imageio.v2 as imageio
    import mujoco

    from aibojax.sim.gait_eval import gait_controls

    path = Path(path)
    command = WalkCommand(theta=np.float32(cells.theta[cell]),
                          backward=np.float32(cells.backward[cell]))
    n_frames = int(round(seconds / C.CONTROL_DT))
    ctrls = np.asarray(gait_controls(world, np.asarray(params, np.float32), command, n_frames))
    model = world.mj_model
    data = mujoco.MjData(model)
    data.qpos[:], data.ctrl[:] = world.stand_qpos, world.stand_ctrl
    mujoco.mj_forward(model, data)
    try:
        renderer = mujoco.Renderer(model, *VIDEO_SIZE)
    except Exception as err:  # noqa: BLE001 - any GL failure means: no video here
        warnings.warn(f"no video: offscreen GL unavailable ({err}); set MUJOCO_GL=egl or osmesa",
                      stacklevel=2)
        return None
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    cam.distance, cam.elevation, cam.azimuth = 0.9, -20.0, 120.0
    scene = mujoco.MjvOption()
    scene.geomgroup[3] = 1  # the torso and head are collision geoms (group 3): show them
    every = max(1, int(round(1.0 / (VIDEO_FPS * C.CONTROL_DT))))
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".mp4")
    os.close(fd)
    try:
        with warnings.catch_warnings():
            # imageio starts ffmpeg by fork + exec, which is safe beside JAX's threads.
            warnings.filterwarnings("ignore", "os.fork", RuntimeWarning)
            writer = imageio.get_writer(tmp, fps=VIDEO_FPS, macro_block_size=8)
    except Exception as err:  # noqa: BLE001 - no mp4 backend (imageio-ffmpeg) here
        renderer.close()
        os.remove(tmp)
        warnings.warn(f"no video: cannot write mp4 ({err}); install imageio-ffmpeg",
                      stacklevel=2)
        return None
    with writer:
        for i, leg_ctrl in enumerate(ctrls):
            data.ctrl[:12] = leg_ctrl
            mujoco.mj_step(model, data, nstep=world.substeps)
            if i % every == 0:
                renderer.update_scene(data, camera=cam, scene_option=scene)
                writer.append_data(renderer.render())
    renderer.close()
    os.replace(tmp, path)
    return str(path)
