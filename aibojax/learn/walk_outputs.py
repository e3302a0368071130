"""Pictures and recordings of a walk-learning run: the learning curve (PNG), a video of the
walk (mp4) and a walk episode the AIBO Controller replays (.npz).

Walk episode file (``write_episode``; ``format`` = ``EPISODE_FORMAT``, ``schema_version``
``EPISODE_SCHEMA_VERSION`` = 1), an ``.npz`` read through NumPy without pickles:
``time`` (T,) s, ``pose`` (T, 3) the torso's planar pose (x m, y m, yaw rad), ``joints``
(T, J) rad the robot's hinge joints in model order, one record every ``1 / EPISODE_HZ``
s, and ``header``: UTF-8 JSON bytes with ``format``, ``schema_version``, ``theta`` (rad,
the walk direction), ``backward``, ``seconds``, ``hz`` and ``joint_names`` (J,). The walk
world has no ball and no teammates.
"""

from __future__ import annotations

import math
import os
import subprocess
import warnings
from pathlib import Path

import numpy as np

from aibojax.gl import OffscreenGLError, TorsoView
from aibojax.io.common import atomic_write_figure, publish, temp_file_beside, write_npz_with_header
from aibojax.motion.walk import WalkCommand
from aibojax.robot import constants as C

VIDEO_FPS = 25
VIDEO_SIZE = (240, 320)  # height, width in pixels
EPISODE_FORMAT = "aibojax.walk_episode"
EPISODE_SCHEMA_VERSION = 1
EPISODE_HZ = 25  # records per second of a walk episode


def learning_curve_figure(history: list[dict], cells):
    """Small multiples of score and speed against iteration: one row of two panels per
    walk type and direction of travel (forward, backward), one thin line per Theta
    coloured round a colour wheel, the mean over the row's Thetas in black, and each
    turning cell as a grey dashed (in place) or dotted (while walking) line.

    ``history`` rows (as the training log writes them) carry ``iteration``, ``cell``
    (index into ``cells``), ``score`` and ``term_speed``. Returns the matplotlib Figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(
        (int(cells.type_index[c]), bool(cells.backward[c])) for c in range(len(cells))))
    fig, axes = plt.subplots(len(groups), 2, figsize=(11, 1.2 + 2.4 * len(groups)),
                             sharex=True, squeeze=False)
    wheel = plt.get_cmap("hsv")
    for row, (ti, back) in zip(axes, groups, strict=True):
        members = [c for c in range(len(cells))
                   if cells.type_index[c] == ti and bool(cells.backward[c]) == back]
        for ax, key in zip(row, ("score", "term_speed"), strict=True):
            curves = []
            for c in members:
                rows = [r for r in history if r["cell"] == c]
                its = np.array([r["iteration"] for r in rows])
                values = np.array([r[key] for r in rows])
                theta, turn = float(cells.theta[c]), float(cells.turn[c])
                if turn:  # a turning cell: grey, dashed, and not in the mean over Theta
                    ax.plot(its, values, lw=1.2, color="0.4", ls="--" if turn >= 1 else ":",
                            label=f"turning, share {turn:.1f}")
                    continue
                ax.plot(its, values, lw=0.9, alpha=0.8,
                        color=wheel((theta + math.pi) / (2 * math.pi)),
                        label=f"\u0398 = {math.degrees(theta):+.0f}\u00b0")
                curves.append(values)
            if len(curves) > 1 and len({len(v) for v in curves}) == 1:
                ax.plot(its, np.mean(curves, axis=0), color="k", lw=2.0,
                        label="mean over \u0398")
            ax.grid(alpha=0.3)
        way = "backward" if back else "forward"
        row[0].set_title(f"walk type '{cells.type_names[ti]}', {way}: score")
        row[1].set_title(f"walk type '{cells.type_names[ti]}', {way}: speed")
        row[0].set_ylabel("fitness (m/s equivalent)")
        row[1].set_ylabel("speed along \u0398 (m/s)")
    axes[0, 1].legend(fontsize=7, ncol=2, loc="best")
    for ax in axes[-1]:
        ax.set_xlabel("iteration")
    fig.suptitle("walk learning: current policy of each cell (\u0398: walking direction "
                 "relative to the body)")
    fig.tight_layout()
    return fig


def plot_learning_curve(history: list[dict], cells, path: str | Path) -> None:
    """``learning_curve_figure`` written to ``path`` as PNG."""
    import matplotlib.pyplot as plt

    fig = learning_curve_figure(history, cells)
    atomic_write_figure(path, fig)
    plt.close(fig)


def _frame_count(seconds: float) -> int:
    return int(round(seconds / C.CONTROL_DT))


def _walk(world, params: np.ndarray, theta: float, backward: bool, seconds: float):
    """The gait ``params`` (D,) walking in direction ``theta`` in the nominal world, in C
    MuJoCo: (model, data, frames), where iterating ``frames`` steps ``data`` by one 8 ms
    control frame and yields the frame's index."""
    import mujoco

    from aibojax.sim.gait_eval import gait_controls

    command = WalkCommand(theta=np.float32(theta), backward=np.float32(backward))
    ctrls = np.asarray(gait_controls(world, np.asarray(params, np.float32), command,
                                     _frame_count(seconds)))
    model = world.mj_model
    data = mujoco.MjData(model)
    data.qpos[:], data.ctrl[:] = world.stand_qpos, world.stand_ctrl
    mujoco.mj_forward(model, data)

    def frames():
        for i, leg_ctrl in enumerate(ctrls):
            data.ctrl[:12] = leg_ctrl
            mujoco.mj_step(model, data, nstep=world.substeps)
            yield i

    return model, data, frames()


def write_episode(world, params: np.ndarray, theta: float, backward: bool, seconds: float,
                  path: str | Path) -> str:
    """Record ``seconds`` of the (D,) gait ``params`` walking in direction ``theta`` (rad;
    ``backward``: facing away) in the nominal world, C MuJoCo, atomically to ``path`` (a
    walk episode file, module docstring); returns the path."""
    import mujoco

    from aibojax.sim.walk_world import torso_up_and_yaw

    model, data, frames = _walk(world, params, theta, backward, seconds)
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    columns = model.jnt_qposadr[hinges]
    every = max(1, int(round(1.0 / (EPISODE_HZ * C.CONTROL_DT))))
    time, qpos = [], []
    for i in frames:
        if (i + 1) % every == 0:
            time.append(data.time)
            qpos.append(data.qpos.copy())
    qpos = np.asarray(qpos)
    _, yaw, _, _ = torso_up_and_yaw(qpos[:, 3:7].T)
    pose = np.stack([qpos[:, 0], qpos[:, 1], np.asarray(yaw)], -1)
    header = {"format": EPISODE_FORMAT, "schema_version": EPISODE_SCHEMA_VERSION,
              "theta": float(theta), "backward": bool(backward), "seconds": float(seconds),
              "hz": EPISODE_HZ, "joint_names": [model.joint(j).name for j in hinges]}
    write_npz_with_header(path, {"time": np.asarray(time, np.float64),
                                 "pose": pose.astype(np.float32),
                                 "joints": qpos[:, columns].astype(np.float32)}, header)
    return str(path)


def write_video(world, params: np.ndarray, theta: float, backward: bool, seconds: float,
                path: str | Path, required: bool = False, progress: bool = True) -> str | None:
    """Render ``seconds`` of the (D,) gait ``params`` walking in direction ``theta``
    (rad; ``backward``: facing away) in the nominal world, from a camera following the
    torso, to an mp4 at ``path``; returns the path. Where no offscreen GL context or mp4
    encoder (ffmpeg) exists: raises ``OffscreenGLError`` or ``RuntimeError`` if
    ``required``, else warns and returns None. ``progress``: a bar over the frames."""
    from tqdm import tqdm

    path = Path(path)
    model, data, frames = _walk(world, params, theta, backward, seconds)
    try:
        view = TorsoView(model, *VIDEO_SIZE)
    except OffscreenGLError as err:
        if required:
            raise
        warnings.warn(f"no video: {err}", stacklevel=2)
        return None
    every = max(1, int(round(1.0 / (VIDEO_FPS * C.CONTROL_DT))))
    tmp = temp_file_beside(path, suffix=".tmp.mp4")
    try:
        try:
            encoder = _start_ffmpeg(tmp, VIDEO_SIZE, VIDEO_FPS)
        except (ImportError, OSError, RuntimeError) as err:  # no ffmpeg binary here
            message = f"no video: cannot start ffmpeg ({err}); install imageio-ffmpeg"
            if required:
                raise RuntimeError(message) from None
            warnings.warn(message, stacklevel=2)
            return None
        try:
            for i in tqdm(frames, desc="video", unit="step", total=_frame_count(seconds),
                          disable=not progress):
                if i % every == 0:
                    encoder.stdin.write(np.ascontiguousarray(view.frame(data)).tobytes())
        except BrokenPipeError:  # ffmpeg ended early: its exit status and message say why
            pass
        finally:
            _, errors = encoder.communicate()
        if encoder.returncode != 0:
            message = f"no video: ffmpeg failed ({errors.decode(errors='replace')[-300:]})"
            if required:
                raise RuntimeError(message)
            warnings.warn(message, stacklevel=2)
            return None
        publish(tmp, path)
    finally:
        view.close()
        if os.path.exists(tmp):
            os.remove(tmp)
    return str(path)


def _start_ffmpeg(path: str, size: tuple[int, int], fps: int) -> subprocess.Popen:
    """An ffmpeg process encoding raw (H, W, 3) uint8 RGB frames from its stdin into an
    H.264 mp4 at ``path``. It runs in its own process group (Ctrl-C stops the job, not the
    encoder mid-file) set by ``process_group``, not by a Python ``preexec_fn`` as
    imageio-ffmpeg does: with no Python code to run in the child, the interpreter spawns it
    without ``fork()``, which is unsafe beside JAX's threads (and JAX warns of it)."""
    import imageio_ffmpeg

    height, width = size
    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error",
           "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}", "-r", str(fps),
           "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-f", "mp4", path]
    return subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, process_group=0)
