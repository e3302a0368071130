"""Calibrate the vision pipeline on rendered frames and export the robot's tables.

    python train/vision.py --config configs/vision.yaml --out out/vision [key=value ...]

Renders ``pages`` uniformly coloured calibration pages and fits the chromatic distortion
(seed 4.1), then renders ``train_frames`` frames under randomized lighting, corrects them
and learns the colour classes and the 128^3 LUT from the renderer's labels (seed 4.2).
Writes to --out: color_lut.json + color_lut.bin (the LUT, with the learned class centres,
weights and margin in the header), distortion_tables.json (fitted alpha, beta and the
lookup tables) and config.yaml (the resolved config). Score them with
``eval/eval_vision.py --tables <out>``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax
import numpy as np

from aibojax.config import ConfigError, dump_config, load_config
from aibojax.io.color_lut import write_color_lut
from aibojax.io.distortion_tables import write_distortion_tables
from aibojax.vision import pipeline


def train(cfg: pipeline.VisionConfig, out: str | Path, progress: bool = True) -> dict:
    """Calibrate from rendered pages and frames, export the tables into ``out``.

    Returns a summary: fitted ``alpha`` and ``beta`` (3 floats each, per pixel^2, Y Cb
    Cr), ``calibration_s`` (wall seconds, compile included) and the written ``files``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    k_cal, _ = pipeline.job_keys(cfg)
    t0 = time.perf_counter()
    cal = jax.block_until_ready(
        pipeline.calibrate(cfg, pipeline.render_params(cfg), k_cal, progress)
    )
    calibration_s = time.perf_counter() - t0
    lut_path, distortion_path = pipeline.table_paths(out)
    model, dt = cal.distortion_model, cal.tables.distortion
    write_distortion_tables(
        distortion_path, model.alpha, model.beta, np.asarray(dt.radius), np.asarray(dt.actual)
    )
    # The header keeps the learned model so eval can check the LUT rebuilds bit for bit.
    write_color_lut(
        lut_path,
        np.asarray(cal.tables.lut),
        {
            "margin": cfg.margin,
            "centres": np.asarray(cal.color_model.centres).tolist(),
            "weights": np.asarray(cal.color_model.weights).tolist(),
        },
    )
    return {
        "alpha": np.asarray(model.alpha).tolist(),
        "beta": np.asarray(model.beta).tolist(),
        "calibration_s": calibration_s,
        "files": sorted(p.name for p in out.iterdir()),
    }


def parse_config(argv, default_out: str, description: str, tables: bool = False):
    """Parse the job's command line: (args, config), or (args, None) after printing the
    ``ConfigError`` (it names the key) to stderr. ``tables`` adds eval's --tables."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--config", default="configs/vision.yaml", help="YAML config")
    ap.add_argument("--out", default=default_out, help="output directory")
    if tables:
        ap.add_argument(
            "--tables",
            default=None,
            help="folder of exported tables (from train/vision.py); default: train into --out",
        )
    ap.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    ap.add_argument("overrides", nargs="*", help="key=value config overrides")
    args = ap.parse_args(argv)
    try:
        return args, load_config(pipeline.VisionConfig, args.config, args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return args, None


def main(argv: list[str] | None = None) -> int:
    """Command line entry; returns the exit status (2 for a config error)."""
    args, cfg = parse_config(argv, "out/vision", __doc__.splitlines()[0])
    if cfg is None:
        return 2
    summary = train(cfg, args.out, progress=not args.no_progress)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
