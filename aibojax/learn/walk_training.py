"""Learn walk parameters for every cell by policy gradient, with checkpoints and exports.

``train(config, out_dir)`` runs the Kohl & Stone learner (``aibojax.learn.pg``) on all
cells of ``config.cells`` at once: each iteration scores C cells x (t + 1) policies x k
worlds in one batched evaluation. The jittable halves ``pg_propose``/``pg_update`` run
around the evaluation, which may be C MuJoCo on CPU threads (not traceable) or MJX.

Outputs in ``out_dir``:
  config.yaml          the resolved config
  log.csv              one row per iteration and cell: score, each fitness term, ...
  tb/                  the same as tensorboard scalars
  ckpt/                orbax checkpoints of the whole training state (resume point)
  learning_curve.png   score and speed against iteration, per cell
  walk_table.json/.csv the learned table (``aibojax.io.walk_table``), each entry measured
                       in ``final_eval_worlds`` fresh randomized worlds
  summary.json         headline numbers (best forward speed, wall-clock, steps/s)
  walk.mp4             a video of the forward cell's walk (``video_seconds``; where
                       offscreen GL and ffmpeg exist)
  walk_episode.npz     the same walk recorded for the AIBO Controller's replay
                       (``aibojax.learn.walk_outputs``: format in its docstring)

A killed run restarted with the same config and ``out_dir`` resumes from the latest
checkpoint and ends with the same parameters as an uninterrupted run. A finished or
interrupted run continues for more ``iterations`` (40, then ``iterations=80`` into the
same folder, ends bit for bit where an 80-iteration run ends: nothing depends on the
total count). A config that changes the trajectory (any key but ``RESUMABLE_CHANGES``)
is refused before anything in ``out_dir`` is touched.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime
import io
import json
import secrets
import signal
import sys
import threading
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from aibojax.config import (
    ConfigError,
    checked,
    config_to_dict,
    dump_config,
    non_negative,
    one_of,
    positive,
)
from aibojax.io.common import TableError, atomic_write_text, write_json_document
from aibojax.io.walk_table import (
    WalkTable,
    config_hash,
    load_walk_table,
    utc_now,
    write_walk_table,
)
from aibojax.learn.checkpoint import (
    CheckpointError,
    TrainingCheckpoints,
    latest_step,
    read_metadata,
)
from aibojax.learn.pg import PGConfig, PGState, pg_init, pg_propose, pg_update
from aibojax.learn.walk_objective import TERMS, CellGrid, Cells, WalkObjective
from aibojax.motion.walk import DEFAULT_VECTOR, EPSILON, LOWER, PARAM_NAMES, PARAM_UNITS, UPPER
from aibojax.progress import phase
from aibojax.sim.randomization import Randomization
from aibojax.sim.walk_world import WalkWorld


@dataclasses.dataclass(frozen=True)
@checked
class LearnerConfig:
    """Policy-gradient settings; bounds and perturbations come from ``WalkParams``."""

    num_policies: int = dataclasses.field(default=15, metadata=positive())  # t
    step_size: float = dataclasses.field(default=2.0, metadata=positive())  # in epsilons
    optimizer: str = dataclasses.field(default="sgd", metadata=one_of("sgd", "adam"))
    epsilon_scale: float = dataclasses.field(default=1.0, metadata=positive())


@dataclasses.dataclass(frozen=True)
@checked
class WalkTrainConfig:
    """The walk-learning job (``configs/walk.yaml``)."""

    seed: int = 0  # of every random draw: policies and worlds
    iterations: int = dataclasses.field(default=30, metadata=positive())
    cells: CellGrid = CellGrid()
    learner: LearnerConfig = LearnerConfig()
    worlds_per_policy: int = dataclasses.field(default=2, metadata=positive())  # k
    episode_seconds: float = dataclasses.field(default=3.0, metadata=positive())  # s
    warmup_seconds: float = dataclasses.field(default=1.0, metadata=positive())  # s, unscored
    backend: str = dataclasses.field(default="mujoco", metadata=one_of("mujoco", "mjx"))
    physics: str = dataclasses.field(default="fast", metadata=one_of("fast", "fast_cg", "accurate"))
    servo: str = dataclasses.field(default="ers7", metadata=one_of("ers7", "ideal"))
    randomization: Randomization = Randomization()
    checkpoint_every: int = dataclasses.field(default=5, metadata=positive())  # iterations
    final_eval_worlds: int = dataclasses.field(default=100, metadata=positive())  # per cell
    video_seconds: float = dataclasses.field(
        default=4.0, metadata=non_negative())  # s, 0: no video and no walk episode

    def __post_init__(self) -> None:
        if self.warmup_seconds >= self.episode_seconds:
            raise ConfigError(f"must be below 'episode_seconds' = {self.episode_seconds!r}",
                              "warmup_seconds", self.warmup_seconds)


def pg_config(cfg: WalkTrainConfig) -> PGConfig:
    return PGConfig(
        lower=tuple(map(float, LOWER)),
        upper=tuple(map(float, UPPER)),
        epsilon=tuple(float(e) * cfg.learner.epsilon_scale for e in EPSILON),
        num_policies=cfg.learner.num_policies,
        step_size=cfg.learner.step_size,
        optimizer=cfg.learner.optimizer,
    )


LOG_COLUMNS = ("iteration", "cell", "label", "score", *(f"term_{t}" for t in TERMS),
               "fall_rate", "drift_abs", "best_score", "env_steps", "wall_s", "steps_per_s")


def _objective(cfg: WalkTrainConfig, world: WalkWorld) -> WalkObjective:
    return WalkObjective.for_grid(world, cfg.cells, cfg.worlds_per_policy, cfg.episode_seconds,
                                  cfg.warmup_seconds, cfg.backend, cfg.randomization)


@dataclasses.dataclass
class TrainResult:
    """``table``/``summary`` are None/{} where the run stopped before ``iterations``
    (``stop_after``, or ``interrupted`` by Ctrl-C: a checkpoint was saved either way)."""

    state: PGState
    cells: Cells
    history: list[dict]
    table: WalkTable | None
    summary: dict
    interrupted: bool = False


class RunConflict(ConfigError):
    """``out_dir`` holds a run that this config cannot continue; nothing was touched."""


# Keys that do not change the training trajectory: a run may be continued with others.
RESUMABLE_CHANGES = ("iterations", "checkpoint_every", "final_eval_worlds", "video_seconds")


def run_config(cfg: WalkTrainConfig) -> dict:
    """The part of the resolved config that the training trajectory depends on."""
    return {k: v for k, v in config_to_dict(cfg).items() if k not in RESUMABLE_CHANGES}


def check_out_dir(cfg: WalkTrainConfig, out_dir: str | Path) -> int:
    """Iterations already done by the run in ``out_dir`` that ``cfg`` continues (0 for a
    new run). Reads only: raises ``RunConflict`` (one line: why, and what to do) where the
    folder holds a run of other settings or of more iterations, or is not a folder."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise RunConflict(f"--out {out} is a file, not a folder")
    step = latest_step(out / "ckpt")
    if step is None:
        return 0
    advice = f"use another --out, or --force-new to move {out} aside to {aside_path(out)}"
    try:
        stored = read_metadata(out / "ckpt", step).get("run_config")
    except CheckpointError as err:
        raise RunConflict(f"{err}; {advice}") from None
    if stored is None:
        raise RunConflict(f"{out} holds a run of an older aibojax version; {advice}")
    differences = _differences(stored, canonical(run_config(cfg)))
    if differences:
        raise RunConflict(f"{out} holds a run with other settings ({', '.join(differences)}); "
                          f"{advice}")
    if step > cfg.iterations:
        raise RunConflict(f"{out} holds a run of {step} iterations, more than iterations="
                          f"{cfg.iterations}; pass iterations>={step} to continue it, or {advice}")
    return step


def canonical(config: dict) -> dict:
    """``config`` as it reads back from JSON (tuples become lists)."""
    return json.loads(json.dumps(config))


def _differences(stored: dict, wanted: dict, prefix: str = "") -> list[str]:
    """``key: stored -> wanted`` for every leaf key that differs, dotted."""
    found = []
    for key in sorted(set(stored) | set(wanted)):
        a, b = stored.get(key, "(absent)"), wanted.get(key, "(absent)")
        if isinstance(a, dict) and isinstance(b, dict):
            found += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            found.append(f"{prefix}{key}: {a!r} in the run, {b!r} now")
    return found


def aside_path(out: Path) -> Path:
    """Where ``--force-new`` moves an existing run: ``<out>.old-<UTC time>``."""
    stamp = datetime.datetime.now(datetime.UTC).strftime("%Y%m%d-%H%M%S")
    return out.with_name(f"{out.name}.old-{stamp}")


def set_aside(out_dir: str | Path) -> Path | None:
    """Move an existing ``out_dir`` to ``aside_path`` (kept, not deleted); returns where,
    or None where there was nothing to move."""
    out = Path(out_dir)
    if not out.exists():
        return None
    target = aside_path(out)
    out.rename(target)
    return target


def train(cfg: WalkTrainConfig, out_dir: str | Path, progress: bool = True,
          stop_after: int | None = None) -> TrainResult:
    """Run, resume or extend the job of ``cfg`` into ``out_dir``; see the module docstring.

    Checks first (``check_out_dir``) and raises ``RunConflict`` before writing anything.
    ``stop_after`` ends the run after that many iterations of this call (for tests and
    time-boxed benchmarks); a later call resumes. Ctrl-C (in the main thread) stops after
    the current iteration with a checkpoint (``TrainResult.interrupted``); a second one
    stops at once.
    """
    out = Path(out_dir)
    check_out_dir(cfg, out)
    out.mkdir(parents=True, exist_ok=True)
    dump_config(cfg, out / "config.yaml")
    chash = config_hash(config_to_dict(cfg))
    world = WalkWorld.create(cfg.physics, cfg.servo)
    objective = _objective(cfg, world)
    cells = objective.cells
    pgc = pg_config(cfg)
    propose = jax.jit(lambda s: pg_propose(s, pgc))
    update = jax.jit(lambda s, p, sc: pg_update(s, pgc, p, sc))

    init = np.broadcast_to(DEFAULT_VECTOR, (len(cells), DEFAULT_VECTOR.size))
    state = pg_init(jax.random.key_data(jax.random.key(cfg.seed)), jnp.asarray(init), pgc)
    history: list[dict] = []
    env_steps, wall = 0, 0.0
    interrupted = False
    with TrainingCheckpoints(out / "ckpt", keep=2) as ckpt:
        if ckpt.latest_step() is not None:
            state, meta = ckpt.restore(like=state)
            history, env_steps, wall = meta["history"], meta["env_steps"], meta["wall_s"]
        start = int(state.iteration)
        end = cfg.iterations if stop_after is None else min(cfg.iterations, start + stop_after)
        if start == cfg.iterations and _finished(out, chash):
            return TrainResult(state, cells, history, load_walk_table(out / "walk_table.json"),
                               json.loads((out / "summary.json").read_text()))
        run_meta = {"run_config": canonical(run_config(cfg)), "config_hash": chash}
        logger = _TensorboardLog(out / "tb", history)
        bar = tqdm(range(start, end), initial=start, total=cfg.iterations, disable=not progress,
                   desc="walk PG", unit="it")
        with _StopRequest() as stop:
            for it in bar:
                t0 = time.perf_counter()
                proposal = propose(state)
                ev = objective.evaluate(np.asarray(proposal.thetas), proposal.eval_key)
                state, _ = update(state, proposal, jnp.asarray(ev.score, jnp.float32))
                wall += time.perf_counter() - t0
                env_steps += ev.physics_steps
                rows = _log_rows(it, cells, ev, np.asarray(state.best_score), env_steps, wall)
                history.extend(rows)
                logger.write(it, rows)
                bar.set_postfix(best_speed=f"{max(r['term_speed'] for r in history):.3f}",
                                speed=f"{ev.terms['speed'][:, 0].mean():.3f}",
                                steps_s=f"{ev.physics_steps / ev.seconds:,.0f}")
                interrupted = stop.requested
                if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == end or interrupted:
                    _write_log(out / "log.csv", history)
                    ckpt.save(it + 1, state, {**run_meta, "history": history,
                                              "env_steps": env_steps, "wall_s": wall})
                if interrupted:
                    break
            interrupted = stop.requested  # also when it came during the last save
        bar.close()
        logger.close()
    if interrupted or int(state.iteration) < cfg.iterations:
        return TrainResult(state, cells, history, None, {}, interrupted)
    table, summary = export(cfg, objective, state, chash, out, history, env_steps, wall,
                            progress)
    return TrainResult(state, cells, history, table, summary)


def _finished(out: Path, chash: str) -> bool:
    """Whether ``out`` holds the exported table and summary of exactly this config."""
    try:
        return (load_walk_table(out / "walk_table.json").config_hash == chash
                and (out / "summary.json").is_file())
    except (OSError, TableError):
        return False


class _StopRequest:
    """Within the block, the first SIGINT (Ctrl-C) only sets ``requested`` so that the
    loop can stop at an iteration boundary with a checkpoint; a second one interrupts."""

    def __enter__(self) -> _StopRequest:
        self.requested = False
        self._previous = None
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True
        print("\nCtrl-C: stopping after this iteration with a checkpoint "
              "(Ctrl-C again to quit now, losing it)", file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _log_rows(it, cells: Cells, ev, best, env_steps, wall) -> list[dict]:
    return [
        {"iteration": it + 1, "cell": c, "label": cells.label(c),
         "score": float(ev.score[c, 0]),
         **{f"term_{t}": float(ev.terms[t][c, 0]) for t in TERMS},
         "fall_rate": float(ev.fall_rate[c, 0]), "drift_abs": float(ev.drift_abs[c, 0]),
         "best_score": float(best[c]), "env_steps": int(env_steps), "wall_s": float(wall),
         "steps_per_s": float(ev.physics_steps / max(ev.seconds, 1e-9))}
        for c in range(len(cells))
    ]


def _write_log(path: Path, history: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=LOG_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(history)
    atomic_write_text(path, buf.getvalue())


class _TensorboardLog:
    """Scalars per cell, in one event file: a resumed run writes the checkpoint's history
    into a new file, then removes the old ones (which may hold events a killed run wrote
    past its checkpoint), so tb/ always holds exactly the checkpointed run."""

    def __init__(self, logdir: Path, history: list[dict]):
        from tensorboardX import SummaryWriter

        old = sorted(logdir.glob("events.out.tfevents.*")) if logdir.is_dir() else []
        # A random suffix: a new file never takes the name of an old one (same second).
        self._writer = SummaryWriter(str(logdir), filename_suffix=f".{secrets.token_hex(4)}")
        for it in sorted({r["iteration"] for r in history}):
            self.write(it - 1, [r for r in history if r["iteration"] == it])
        self._writer.flush()
        for path in old:
            path.unlink()

    def write(self, it: int, rows: list[dict]) -> None:
        for row in rows:
            for name in ("score", *(f"term_{t}" for t in TERMS), "fall_rate"):
                self._writer.add_scalar(f"{row['label']}/{name}", row[name], it + 1)
        self._writer.add_scalar("throughput/steps_per_s", rows[0]["steps_per_s"], it + 1)

    def close(self) -> None:
        self._writer.close()


def export(cfg, objective: WalkObjective, state: PGState, chash: str, out: Path,
           history: list[dict], env_steps: int, wall: float, progress: bool = True):
    """Measure the final and the best-scored parameters of every cell in fresh worlds,
    keep the better of the two, write the walk table, plots and summary."""
    cells = objective.cells
    candidates = np.stack([np.asarray(state.theta), np.asarray(state.best_theta)], axis=1)
    key = jax.random.fold_in(jax.random.key(cfg.seed), 10**6)  # worlds never trained on
    with phase(f"final evaluation: {len(cells)} cells x 2 candidates x "
               f"{cfg.final_eval_worlds} fresh worlds", progress):
        ev = objective.evaluate(candidates, key, num_worlds=cfg.final_eval_worlds)
    pick = np.argmax(ev.score, axis=1)
    rows = np.arange(len(cells))
    params = candidates[rows, pick]
    # The same gaits at half stride in the same worlds: how the velocity scales with the
    # stride fraction (the omnidirectional walk interpolates through it). Both candidates
    # again, so that MJX reuses the compiled program of the same shape.
    with phase("the same at half stride", progress):
        half = objective.evaluate(candidates, key, num_worlds=cfg.final_eval_worlds, speed=0.5)
    turning = cells.turn != 0
    full_v = np.where(turning, ev.turn_rate[rows, pick], ev.speed_mean[rows, pick])
    half_v = np.where(turning, half.turn_rate[rows, pick], half.speed_mean[rows, pick])
    half_stride = np.where(np.abs(full_v) > 1e-6, half_v / np.where(full_v == 0, 1, full_v), 0.5)
    table = WalkTable(
        param_names=PARAM_NAMES,
        param_units=tuple(PARAM_UNITS[n] for n in PARAM_NAMES),
        walk_type=np.array([cells.type_names[i] for i in cells.type_index]),
        theta=cells.theta,
        direction=np.where(cells.backward, "backward", "forward"),
        params=params.astype(np.float64),
        speed_mean=ev.speed_mean[rows, pick],
        speed_std=ev.speed_std[rows, pick],
        drift=ev.drift_abs[rows, pick],
        fall_rate=ev.fall_rate[rows, pick],
        roll_pitch_rms=ev.roll_pitch_rms[rows, pick],
        num_worlds=np.full(len(cells), cfg.final_eval_worlds, np.int64),
        config_hash=chash,
        created=utc_now(),
        lower=LOWER.astype(np.float64),
        upper=UPPER.astype(np.float64),
        turn=cells.turn.astype(np.float64),
        turn_rate=ev.turn_rate[rows, pick],
        half_stride=half_stride,
    )
    write_walk_table(out / "walk_table.json", table)
    from aibojax.learn.walk_outputs import plot_learning_curve, write_episode, write_video

    with phase("plotting the learning curve", progress):
        plot_learning_curve(history, cells, out / "learning_curve.png")
    forward = int(np.argmin(np.abs(cells.theta) + cells.backward + np.abs(cells.turn)))
    video = None
    if cfg.video_seconds > 0:
        write_episode(objective.world, params[forward], cells.theta[forward],
                      cells.backward[forward], cfg.video_seconds, out / "walk_episode.npz")
        video = write_video(objective.world, params[forward], cells.theta[forward],
                            cells.backward[forward], cfg.video_seconds, out / "walk.mp4",
                            progress=progress)
    summary = {
        "iterations": cfg.iterations,
        "cells": len(cells),
        "forward_cell": cells.label(forward),
        "forward_speed_mean": float(table.speed_mean[forward]),
        "forward_speed_std": float(table.speed_std[forward]),
        "forward_fall_rate": float(table.fall_rate[forward]),
        "limits": table.limits,
        "eval_worlds": cfg.final_eval_worlds,
        "env_steps": int(env_steps),
        "train_wall_s": float(wall),
        "steps_per_s": float(env_steps / max(wall, 1e-9)),
        "video": video,
        "device": str(jax.devices()[0]),
    }
    write_json_document(out / "summary.json", summary)
    return table, summary
