"""Learn walk parameters by policy gradient in many randomized ERS-7 worlds.

    python train/walk.py --config configs/walk.yaml --out out/walk [key=value ...]

Overrides use the config's dotted keys, e.g. ``iterations=50 cells.num_directions=4
learner.optimizer=adam``. Re-running with the same ``--out`` resumes from the latest
checkpoint; outputs are listed in ``aibojax.learn.walk_training``.
"""

from __future__ import annotations

import argparse
import json
import sys

from aibojax.gl import choose_offscreen_gl

choose_offscreen_gl()  # before mujoco is imported: it reads MUJOCO_GL once

from aibojax.config import ConfigError, load_config  # noqa: E402
from aibojax.learn.walk_training import WalkTrainConfig, train  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/walk.yaml", help="YAML config")
    parser.add_argument("--out", default="out/walk", help="output directory")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument("overrides", nargs="*", help="key=value config overrides")
    args = parser.parse_args(argv)
    try:
        cfg = load_config(WalkTrainConfig, args.config, args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    result = train(cfg, args.out, progress=not args.no_progress)
    if result.table is None:
        print(f"stopped at iteration {int(result.state.iteration)}; run again to resume")
        return 0
    print(json.dumps(result.summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
