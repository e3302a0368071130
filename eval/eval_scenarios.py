"""Closed-loop scenarios (striker, localize, kidnap, goalie), each with several
localization methods: success rates with 95% intervals, times, localization error and
ball recall in the loop, a plot, and a top-down video of a few worlds with each robot's
belief drawn over the truth.

    aibojax scenarios --out out/scenarios name=striker worlds=32 seconds=20
    aibojax scenarios --methods plpdl,mcl_srl,oracle name=kidnap
    python eval/eval_scenarios.py ...   (the same)

The striker target run, on a GPU (MJX physics, every world in one batch):

    python eval/eval_scenarios.py --methods plpdl,oracle --no-video --out out/scenarios/striker \
        name=striker start=behind_ball known_start=true worlds=1024 seconds=20 physics=mjx

On the CPU (C MuJoCo): ``physics=mujoco batch=4 stop_scored=true`` runs four worlds at a
time and stops a batch once all four have scored.

Writes ``summary.json``, ``<name>.png`` and ``<name>_<method>.gif`` into ``--out``
(with ``--save-traces`` also ``<name>_<method>_trace.npz``).
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import imageio.v2 as imageio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402
from tqdm import tqdm  # noqa: E402

from aibojax.cli import JobSpec, run_job  # noqa: E402
from aibojax.config import ConfigError, dump_config  # noqa: E402
from aibojax.io.common import atomic_write_figure, atomic_write_text  # noqa: E402
from aibojax.match.render import draw_field  # noqa: E402
from aibojax.sim import scenarios as sc  # noqa: E402


def plot_summary(results: list[dict], path: Path) -> None:
    """Success rates with intervals and localization errors, one bar per method."""
    names = [r["localization"] for r in results]
    rate = np.array([r["success_rate"] for r in results])
    ci = np.array([r["success_ci95"] for r in results])
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    a.bar(names, rate, yerr=np.maximum(np.stack([rate - ci[:, 0], ci[:, 1] - rate]), 0),
          capsize=4, color="#4c72b0")
    a.set_ylim(0, 1.05)
    a.set_ylabel("success rate (95% Wilson interval)")
    a.set_title(f"{results[0]['scenario']}: {results[0]['worlds']} worlds, "
                f"{results[0]['seconds']:.0f} s")
    med = [r["loc_error_m_median"] for r in results]
    p95 = [r["loc_error_m_p95"] for r in results]
    x = np.arange(len(names))
    b.bar(x - 0.2, med, 0.4, label="median")
    b.bar(x + 0.2, p95, 0.4, label="95th percentile")
    b.set_xticks(x, names)
    b.set_ylabel("localization error (m)")
    b.set_title("own pose estimate vs truth")
    b.legend()
    fig.tight_layout()
    atomic_write_figure(path, fig)
    plt.close(fig)


def video(trace: sc.Trace, path: Path, title: str, worlds: int = 4, every: int = 3) -> None:
    """Top-down GIF of the first ``worlds`` worlds: true robot (filled, with heading),
    its belief (ring, dashed heading) and the ball."""
    pose, est, ball = (np.asarray(x)[:worlds] for x in (trace.pose, trace.estimate, trace.ball))
    colours = plt.cm.tab10(np.arange(worlds))
    dt = sc.frame_period()
    frames = []
    for k in tqdm(range(0, pose.shape[1], every), desc=f"video {path.name}", unit="frame"):
        fig, ax = plt.subplots(figsize=(6, 4.4), dpi=80)
        draw_field(ax)
        for w in range(worlds):
            x, y, th = pose[w, k]
            ex, ey, et = est[w, k]
            ax.add_patch(Circle((x, y), 0.1, color=colours[w], zorder=3))
            ax.plot([x, x + 0.2 * np.cos(th)], [y, y + 0.2 * np.sin(th)], "k", lw=1.2, zorder=4)
            ax.add_patch(Circle((ex, ey), 0.12, fill=False, ec=colours[w], lw=1.5, zorder=4))
            ax.plot([ex, ex + 0.25 * np.cos(et)], [ey, ey + 0.25 * np.sin(et)], "--",
                    color=colours[w], lw=1, zorder=4)
            ax.add_patch(Circle(ball[w, k, :2], 0.05, color="#ff8c00", zorder=5))
        ax.set_title(f"{title}   t = {(k + 1) * dt:5.1f} s\n"
                     "filled: true pose, ring: the robot's belief, orange: ball", fontsize=8)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    imageio.mimsave(tmp, frames, duration=1000 * dt * every, loop=0)
    tmp.replace(path)


def _add_arguments(ap) -> None:
    ap.add_argument("--methods", default="plpdl,mcl_srl,oracle",
                    help="comma-separated localization methods to compare")
    ap.add_argument("--no-video", action="store_true")
    ap.add_argument("--save-traces", action="store_true",
                    help="also write each method's trace (<name>_<method>_trace.npz: truth, "
                         "estimates, odometry and observations, for replay_localization)")


SPEC = JobSpec(name="scenarios", description=__doc__, config=sc.ScenarioConfig,
               default_config="configs/scenarios.yaml", default_out="out/scenarios",
               add_arguments=_add_arguments)


def run(cfg: sc.ScenarioConfig, args) -> int:
    methods = args.methods.split(",")
    for m in methods:
        try:
            dataclasses.replace(cfg, localization=m)
        except ValueError as err:  # an unknown method: a user mistake, before any work
            raise ConfigError(f"--methods {m!r}: {err}") from None
    progress = not args.no_progress
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    results = []
    for m in tqdm(methods, desc=f"{cfg.name}: methods", disable=not progress):
        c = dataclasses.replace(cfg, localization=m)
        trace = sc.run(c, progress=progress)
        results.append(sc.summarize(c, trace))
        if args.save_traces:
            sc.save_trace(out / f"{cfg.name}_{m}_trace.npz", trace)
        if not args.no_video:
            video(trace, out / f"{cfg.name}_{m}.gif", f"{cfg.name}, localization: {m}")
    atomic_write_text(out / "summary.json", json.dumps(results, indent=1))
    plot_summary(results, out / f"{cfg.name}.png")
    print(json.dumps(results, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Command line entry; returns the exit status (2 for a user mistake)."""
    return run_job(SPEC, run, argv)


if __name__ == "__main__":
    sys.exit(main())
