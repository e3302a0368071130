"""Pictures of matches: the field from above, a heatmap of ball positions, bar plots of
a round robin, and a replay as an animated GIF or mp4. Writes are atomic."""

from __future__ import annotations

import os
from pathlib import Path

import imageio.v2 as imageio
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Rectangle  # noqa: E402
from tqdm import tqdm  # noqa: E402

from aibojax import field as fieldlib  # noqa: E402
from aibojax.io.common import atomic_write_figure  # noqa: E402
from aibojax.match import tournament  # noqa: E402

TEAM_COLOURS = ("#d62728", "#1f3fbf")  # red, dark blue
GOAL_COLOURS = ("#e8c300", "#4fb3e8")  # yellow (-x), sky-blue (+x)


def draw_field(ax, field: fieldlib.Field = fieldlib.DEFAULT_FIELD, carpet: bool = True,
               metres: bool = False):
    """Carpet, white lines, centre circle and both goals on a matplotlib axis (metres);
    ``metres``: axis ticks and labels in metres, else none."""
    cl, cw = field.carpet_length / 2, field.carpet_width / 2
    if carpet:
        ax.add_patch(Rectangle((-cl, -cw), 2 * cl, 2 * cw, color="#2e8b3a", zorder=0))
    for seg in np.asarray(fieldlib.line_segments(field)):
        ax.plot(seg[:, 0], seg[:, 1], color="white", lw=1.5, zorder=1)
    ax.add_patch(Circle((0, 0), field.centre_circle_radius, fill=False, ec="white", lw=1.5,
                        zorder=1))
    hl, gw, gd = field.length / 2, field.goal_width, field.goal_depth
    for sign, colour in zip((-1, 1), GOAL_COLOURS, strict=True):
        x0 = hl if sign > 0 else -hl - gd
        ax.add_patch(Rectangle((x0, -gw / 2), gd, gw, color=colour, zorder=1))
    for xy in np.asarray(fieldlib.beacon_positions(field)):
        ax.add_patch(Circle(xy, field.beacon_radius, color="#ff69b4", zorder=1))
    ax.set_xlim(-cl - 0.05, cl + 0.05)
    ax.set_ylim(-cw - 0.3, cw + 0.05)
    ax.set_aspect("equal")
    if metres:
        ax.set_xlabel("x (m), toward the sky-blue goal")
        ax.set_ylabel("y (m)")
    else:
        ax.set_xticks([])
        ax.set_yticks([])


def _save_figure(fig, path: str | os.PathLike, dpi: int = 110) -> None:
    atomic_write_figure(path, fig, dpi, bbox_inches="tight")
    plt.close(fig)


def ball_heatmap(ball_xy: np.ndarray, path, field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
                 title: str = "ball positions", bins: tuple[int, int] = (60, 40)) -> None:
    """``ball_heatmap_figure`` saved as PNG."""
    _save_figure(ball_heatmap_figure(ball_xy, field, title, bins), path)


def ball_heatmap_figure(ball_xy: np.ndarray, field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
                        title: str = "ball positions", bins: tuple[int, int] = (60, 40)):
    """Histogram of ball positions (..., 2) metres over the field; returns the Figure."""
    xy = np.asarray(ball_xy).reshape(-1, 2)
    cl, cw = field.carpet_length / 2, field.carpet_width / 2
    hist, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=[[-cl, cl], [-cw, cw]])
    fig, ax = plt.subplots(figsize=(7, 5))
    draw_field(ax, field, metres=True)
    frac = hist.T / max(hist.sum(), 1)
    im = ax.imshow(np.where(frac > 0, frac, np.nan), extent=(xe[0], xe[-1], ye[0], ye[-1]),
                   origin="lower", cmap="inferno", alpha=0.85, zorder=2)
    fig.colorbar(im, ax=ax, fraction=0.03, label="fraction of samples")
    ax.set_title(f"{title} ({len(xy)} samples)")
    return fig


def round_robin_bars(summary: dict, path) -> None:
    """``round_robin_figure`` saved as PNG."""
    _save_figure(round_robin_figure(summary), path)


def round_robin_figure(summary: dict):
    """Two panels of horizontal bars (names on the y axis never overlap): mean goal
    difference per strategy with 95% intervals, and the win/draw/loss shares of each
    pairing from the first-named strategy's side. Returns the Figure."""
    strat = summary["strategies"]
    names = list(strat)
    means = np.array([strat[n]["mean_goal_diff"] for n in names])
    ci = np.array([strat[n]["mean_goal_diff_ci95"] for n in names])
    pairs = summary["pairings"]
    fig, (a1, a2) = plt.subplots(
        1, 2, figsize=(12, 1.5 + 0.35 * max(len(pairs), len(names))),
        gridspec_kw={"width_ratios": (1, 1.4)})
    y = np.arange(len(names))
    a1.barh(y, means, xerr=_error_bars(means, ci), capsize=4, color="#4c72b0")
    a1.set_yticks(y, names)
    a1.invert_yaxis()
    a1.axvline(0, color="k", lw=0.8)
    a1.set_xlabel("mean goal difference per match (goals)")
    a1.set_title("each strategy over all its matches (95% CI)")
    w = np.array([p["win_rate"] for p in pairs])
    d = np.array([p["draw_rate"] for p in pairs])
    lo = np.array([p["loss_rate"] for p in pairs])
    y = np.arange(len(pairs))
    a2.barh(y, w, color="#55a868", label="win")
    a2.barh(y, d, left=w, color="#c0c0c0", label="draw")
    a2.barh(y, lo, left=w + d, color="#c44e52", label="loss")
    werr = np.array([p["win_rate_ci95"] for p in pairs])
    a2.errorbar(w, y, xerr=_error_bars(w, werr), fmt="none", ecolor="k", capsize=3)
    a2.set_yticks(y, [f"{p['a']} vs {p['b']}" for p in pairs], fontsize=8)
    a2.invert_yaxis()
    a2.set_xlim(0, 1)
    a2.set_xlabel("share of matches, first-named strategy's result")
    a2.set_title("each pairing (win share with 95% Wilson CI)")
    # Beside the panel: the stacked bars fill it from 0 to 1, so a legend inside hides one.
    a2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    total = sum(p["matches"] for p in pairs)
    fig.suptitle(f"round robin of team strategies: {total} matches, "
                 f"{total // max(len(pairs), 1)} per pairing")
    fig.tight_layout()
    return fig


def ranking_comparison(comparison: dict, path) -> None:
    """``ranking_comparison_figure`` saved as PNG."""
    _save_figure(ranking_comparison_figure(comparison), path)


def ranking_comparison_figure(comparison: dict):
    """Each strategy's mean goal difference with its 95% interval in two engines
    (``tournament.compare_rankings``), side by side, strategies in the first engine's
    order; the title gives the rank correlation and the verdict. Returns the Figure."""
    engines = comparison["engines"]
    per = comparison["strategies"]
    names = sorted(per, key=lambda n: per[n][engines[0]]["rank"])
    fig, ax = plt.subplots(figsize=(8, 1.8 + 0.5 * len(names)))
    y = np.arange(len(names))
    for k, (engine, colour) in enumerate(zip(engines, ("#4c72b0", "#dd8452"), strict=False)):
        m = np.array([per[n][engine]["mean_goal_diff"] for n in names])
        ci = np.array([per[n][engine]["mean_goal_diff_ci95"] for n in names])
        ax.errorbar(m, y + (k - 0.5) * 0.3, xerr=_error_bars(m, ci), fmt="o", capsize=4,
                    color=colour, label=engine)
    ax.set_yticks(y, names)
    ax.invert_yaxis()
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("mean goal difference per match (goals), 95% interval")
    ax.legend(fontsize=8, loc="lower right")
    rho = comparison["spearman"]
    rho = "undefined" if rho is None else f"{rho:+.2f}"
    ax.set_title(f"rankings of two engines on one schedule: Spearman {rho}\n"
                 f"rankings {tournament.verdict(comparison)}", fontsize=10)
    fig.tight_layout()
    return fig


def _error_bars(value: np.ndarray, ci: np.ndarray) -> np.ndarray:
    """(2, K) lengths below and above ``value`` (K,) of intervals ``ci`` (K, 2). Clipped at
    0: an interval clipped to [0, 1] (a Wilson bound at a rate of 0 or 1) may end a
    rounding error inside its value, which matplotlib refuses."""
    return np.maximum(np.stack([value - ci[:, 0], ci[:, 1] - value]), 0.0)


def _frame(snap: dict, t: float, field: fieldlib.Field, radius: float,
           teams: tuple[str, str]) -> np.ndarray:
    """One replay frame, (H, W, 3) uint8: the field from above, robots in their team's
    colour with a heading tick and a label, the ball, the teams, score and time."""
    fig, ax = plt.subplots(figsize=(6, 4.9), dpi=80)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99)
    draw_field(ax, field)
    ax.set_ylim(-field.carpet_width / 2 - 0.5, field.carpet_width / 2 + 0.35)
    top = field.carpet_width / 2 + 0.15
    ax.text(-0.1, top, f"red: {teams[0]}", ha="right", fontsize=10, color=TEAM_COLOURS[0],
            weight="bold")
    ax.text(0.1, top, f"blue: {teams[1]}", ha="left", fontsize=10, color=TEAM_COLOURS[1],
            weight="bold")
    for i, (x, y, th) in enumerate(snap["poses"]):
        colour = TEAM_COLOURS[i // 4]
        ax.add_patch(Circle((x, y), radius, color=colour, zorder=3))
        ax.plot([x, x + 0.2 * np.cos(th)], [y, y + 0.2 * np.sin(th)], color="k", lw=1.2,
                zorder=4)
        leds = "".join("o" if on else "." for on in snap["leds"][i])
        ax.text(x, y - 0.24, f"{i % 4}{leds}", ha="center", fontsize=6, color="white",
                zorder=4)
    ax.add_patch(Circle(snap["ball_xy"], 0.06, color="#ff8c00", zorder=5))
    s = snap["score"]
    bottom = -field.carpet_width / 2
    ax.text(0, bottom - 0.2, f"red {s[0]} : {s[1]} blue    t = {t:6.1f} s", ha="center",
            fontsize=9)
    ax.text(0, bottom - 0.42, "label: player number, then link LEDs (o lit, . dead); "
            "orange: ball", ha="center", fontsize=7, color="0.3")
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img


def replay(trace, path, dt: float, field: fieldlib.Field = fieldlib.DEFAULT_FIELD,
           fmt: str = "gif", fps: int = 10, every: int = 1, radius: float = 0.12,
           teams: tuple[str, str] = ("team 0", "team 1")) -> None:
    """Animate a single match's trace (leading axis T; every ``every``-th frame) to a GIF
    or mp4 at ``path``. ``teams``: what to call team 0 (red, robots 0-3) and team 1
    (blue, 4-7), e.g. their strategies. Robot labels show their player number and three
    link LEDs (o lit, . dead)."""
    poses, ball = np.asarray(trace.poses), np.asarray(trace.ball_xy)
    score, leds = np.asarray(trace.score), np.asarray(trace.leds)
    frames = [
        _frame({"poses": poses[k], "ball_xy": ball[k], "score": score[k], "leds": leds[k]},
               (k + 1) * dt, field, radius, teams)
        for k in tqdm(range(0, len(poses), every), desc="replay", unit="frame")
    ]
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    if fmt == "gif":
        imageio.mimsave(tmp, frames, duration=1000 / fps, loop=0)
    else:
        imageio.mimsave(tmp, frames, fps=fps, codec="libx264", macro_block_size=1)
    os.replace(tmp, path)
