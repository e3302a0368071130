"""Calibrate the vision pipeline on rendered frames, score it against truth, export tables.

    python eval/eval_vision.py --config configs/vision.yaml --out out/vision [key=value ...]

Writes to --out: color_lut.json + color_lut.bin, distortion_tables.json (the robot's
tables), metrics.json, config.yaml (resolved), classified.png (raw | classified |
truth for a few frames) and debug_*.png (raw, corrected, classified, blobs, lines and
objects overlaid, like the seed's AIBO Controller dialogs).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from aibojax.config import dump_config, load_config
from aibojax.io.color_lut import write_color_lut
from aibojax.io.common import atomic_write_bytes, atomic_write_text
from aibojax.io.distortion_tables import write_distortion_tables
from aibojax.vision import colors, distortion, metrics, pipeline

CLASS_RGB = np.array(
    [
        [30, 140, 50],
        [255, 255, 255],
        [255, 130, 0],
        [240, 220, 0],
        [80, 180, 255],
        [255, 110, 200],
        [210, 0, 0],
        [20, 20, 160],
        [128, 128, 128],
    ],
    np.uint8,
)


def _rgb(ycc) -> np.ndarray:
    return np.asarray(colors.ycbcr_to_rgb(ycc)).astype(np.uint8)


def _png(path: Path, rgb: np.ndarray) -> None:
    ok, buf = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert ok, path
    atomic_write_bytes(path, buf.tobytes())


def _overlay(image_rgb, per, i) -> np.ndarray:
    """Lines (magenta), corners (L cyan, T yellow), ball circle and obstacle edges."""
    out = np.ascontiguousarray(image_rgb.copy())
    ln = per.lines
    for s in np.flatnonzero(np.asarray(ln.valid[i])):
        e = np.round(np.asarray(ln.image_ends[i, s])).astype(int)
        cv2.line(out, tuple(e[0]), tuple(e[1]), (255, 0, 255), 1)
    if bool(per.ball.found[i]):
        c = np.round(np.asarray(per.ball.centre[i])).astype(int)
        cv2.circle(out, tuple(c), max(int(round(float(per.ball.radius[i]))), 1), (0, 0, 255), 1)
    return out


def _blob_view(labels: np.ndarray) -> np.ndarray:
    rng = np.random.default_rng(0)
    n = labels.size
    palette = rng.integers(40, 255, (n + 1, 3)).astype(np.uint8)
    palette[n] = 0
    return palette[labels]


def debug_views(out: Path, frames, stages, per, count: int) -> list[str]:
    names = []
    for i in range(count):
        raw = _rgb(frames.image[i])
        panels = [
            raw,
            _rgb(stages.corrected[i]),
            CLASS_RGB[np.asarray(stages.classes[i])],
            _blob_view(np.asarray(stages.labels[i])),
            _overlay(raw, per, i),
        ]
        grid = np.concatenate(panels, axis=1)
        grid = cv2.resize(grid, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
        name = f"debug_{i:02d}.png"
        _png(out / name, grid)
        names.append(name)
    return names


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default="configs/vision.yaml")
    ap.add_argument("--out", default="out/vision")
    ap.add_argument("overrides", nargs="*", help="key=value config overrides")
    args = ap.parse_args(argv)
    cfg = load_config(pipeline.VisionConfig, args.config, args.overrides)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    params = pipeline.render_params(cfg)
    key = jax.random.PRNGKey(cfg.seed)
    k_cal, k_eval = jax.random.split(key)

    t0 = time.perf_counter()
    cal = pipeline.calibrate(cfg, params, k_cal)
    lut = np.asarray(cal.tables.lut)
    rebuilt = np.asarray(jax.jit(colors.build_lut)(cal.color_model, cfg.margin))
    t_cal = time.perf_counter() - t0
    dt = cal.tables.distortion
    write_distortion_tables(
        out / "distortion_tables.json",
        cal.distortion_model.alpha,
        cal.distortion_model.beta,
        np.asarray(dt.radius),
        np.asarray(dt.actual),
    )
    write_color_lut(
        out / "color_lut.json",
        lut,
        {
            "margin": cfg.margin,
            "centres": np.asarray(cal.color_model.centres).tolist(),
            "weights": np.asarray(cal.color_model.weights).tolist(),
        },
    )

    pparams = pipeline.pipeline_params(cfg)
    run = jax.jit(jax.vmap(pipeline.perceive_stages, in_axes=(0, 0, None, None)), static_argnums=3)
    keys = jax.random.split(k_eval, -(-cfg.eval_frames // cfg.batch))
    collected = []
    for k in tqdm(keys, desc="eval batches"):
        scenes, frames = render_batch(cfg, params, k)
        pipeline.check_inputs(frames.image, scenes.robot_from_camera)
        per, stages = run(frames.image, scenes.robot_from_camera, cal.tables, pparams)
        collected.append((scenes, frames, per, stages.classes))
    scenes, frames, per, classes = jax.tree.map(lambda *x: np.concatenate(x), *collected)

    actual, raw = frames.actual.astype(np.float64), frames.image.astype(np.float64)
    corrected = np.asarray(
        jax.vmap(distortion.correct, in_axes=(0, None))(jnp.asarray(frames.image), dt)
    ).astype(np.float64)
    unclipped = (raw > 0) & (raw < 255)
    true_a, true_b = np.asarray(params.alpha), np.asarray(params.beta)
    result = {
        "frames": int(frames.image.shape[0]),
        "calibration_s": t_cal,
        "distortion": {
            "alpha": np.asarray(cal.distortion_model.alpha).tolist(),
            "beta": np.asarray(cal.distortion_model.beta).tolist(),
            "alpha_rel_error": (
                np.abs(cal.distortion_model.alpha - true_a) / np.abs(true_a)
            ).tolist(),
            "beta_rel_error": (
                np.abs(cal.distortion_model.beta - true_b) / np.abs(true_b)
            ).tolist(),
            "corrected_max_abs_error": float(np.abs(corrected - actual)[unclipped].max()),
            "raw_max_abs_error": float(np.abs(raw - actual)[unclipped].max()),
        },
        "lut": {
            **metrics.pixel_accuracy(classes, frames.truth.classes),
            "rebuild_bit_identical": bool(lut.tobytes() == rebuilt.tobytes()),
        },
        "ball": metrics.ball_metrics(
            per.ball.found, per.ball.position, frames.truth.ball, frames.truth.ball_visible
        ),
        "lines": metrics.line_metrics(
            per.lines,
            frames.truth.lines,
            scenes.robot_pose,
            frames.truth.corners,
            frames.truth.corner_kind,
        ),
        "labels_converged": float(np.mean(per.labels_converged)),
    }
    first = jax.tree.map(lambda x: x[: cfg.batch], collected[0])
    _, stages0 = run(first[1].image, first[0].robot_from_camera, cal.tables, pparams)
    result["debug_views"] = debug_views(out, first[1], stages0, first[2], min(6, cfg.batch))
    strip = [
        np.concatenate(
            [_rgb(frames.image[i]), CLASS_RGB[classes[i]], CLASS_RGB[frames.truth.classes[i]]],
            axis=1,
        )
        for i in range(4)
    ]
    _png(out / "classified.png", np.concatenate(strip, axis=0))
    atomic_write_text(out / "metrics.json", json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return result


def render_batch(cfg, params, key):
    scenes, frames = pipeline.render_frames(cfg, params, key, cfg.batch)
    return jax.tree.map(np.asarray, (scenes, frames))


if __name__ == "__main__":
    main(sys.argv[1:])
