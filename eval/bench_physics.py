"""Benchmark: physics throughput of the ERS-7 walk world, MJX and C MuJoCo, in one run.

    python eval/bench_physics.py --out out/bench/physics.json [--sizes 64,2048]
                                 [--settings fast,accurate] [--frames 20]

For each physics setting and batch size B:
  * ``mjx.step``: ``jit(vmap(mjx.step))`` under a ``fori_loop`` of frames x substeps
    steps, from the standing state;
  * ``env.step``: the brax-wrapped walk env (gait mode: elliptical walk, IK, rate limit,
    physics, reward terms, auto-reset) under a ``fori_loop`` of frames control frames.
Both are reported in physics steps/s (one env step is ``substeps`` physics steps), compile
time apart, and the env as a ratio of raw ``mjx.step`` at the same B (the issue's target
is within 10%). Then C MuJoCo on the same model: one thread of ``mj_step`` and
``mujoco.rollout`` on all CPU threads. Defaults: sizes 64,2048 on CPU and
1024,4096,16384,32768 on a GPU.

``--scenes 1,2,4,8`` adds the match scenes (``aibojax.sim.scene``: field, ball, N robots)
beside the one-robot walk world in the same run: ``mjx.step`` at each batch size and C
MuJoCo ``rollout``, in world-steps/s and robot-steps/s (world steps x robots), each as a
ratio of the walk world's steps/s on the same engine and batch (the issue's target: >= 50%
at 8 robots). ``--robot-contact`` picks the robot-robot contact classes; ``--scene-mjx 0``
skips the MJX scene runs (minutes of compile each on CPU).
"""

from __future__ import annotations

import argparse
import os
import time

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from mujoco import rollout as mj_rollout

from aibojax.benchmark import batch_sizes, compile_and_time, print_table, write_report
from aibojax.field import DEFAULT_FIELD
from aibojax.motion.walk import DEFAULT_VECTOR
from aibojax.sim.scene import SCENE_SETTINGS, build_scene
from aibojax.sim.walk_env import WalkEnv, WalkEnvConfig
from aibojax.sim.walk_world import WalkWorld
from aibojax.sim.wrappers import wrap_for_training


def mjx_raw(world: WalkWorld, batch: int, steps: int) -> dict:
    data = mjx.make_data(world.mjx_model).replace(
        qpos=jnp.asarray(world.stand_qpos), ctrl=jnp.asarray(world.stand_ctrl))
    batched = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), data)
    step = jax.vmap(lambda d: mjx.step(world.mjx_model, d))

    def run(d):
        d = jax.lax.fori_loop(0, steps, lambda _, x: step(x), d)
        return d.qpos

    compile_s, run_s, qpos = compile_and_time(run, batched)
    return {"compile_s": compile_s, "run_s": run_s, "steps_per_s": batch * steps / run_s,
            "finite": bool(np.isfinite(np.asarray(qpos)).all())}


def env_steps(physics: str, world: WalkWorld, batch: int, frames: int) -> dict:
    env = wrap_for_training(WalkEnv(WalkEnvConfig(mode="gait", physics=physics), world),
                            episode_length=1000)
    state = jax.jit(env.reset)(jax.random.split(jax.random.key(0), batch))
    actions = jnp.broadcast_to(jnp.asarray(DEFAULT_VECTOR), (batch, DEFAULT_VECTOR.size))

    def run(s):
        s = jax.lax.fori_loop(0, frames, lambda _, x: env.step(x, actions), s)
        return s.pipeline_state.qpos, s.metrics["speed"]

    compile_s, run_s, (qpos, speed) = compile_and_time(run, state)
    steps = frames * world.substeps
    return {"compile_s": compile_s, "run_s": run_s, "steps_per_s": batch * steps / run_s,
            "finite": bool(np.isfinite(np.asarray(qpos)).all()),
            "mean_speed": float(np.mean(np.asarray(speed)))}


BALL_V0 = 1.5  # m/s: the scene runs start with the ball rolling along +x, clear of robots


def rolling_ball(scene) -> tuple[np.ndarray, np.ndarray]:
    """(qpos, qvel) of the standing scene with the ball at (-1.0, 1.2) m rolling at
    ``BALL_V0`` along +x (spin matching), so each run also measures its deceleration."""
    qpos, qvel = scene.stand_qpos.copy(), np.zeros(scene.model.nv)
    qpos[0:2] = -1.0, 1.2
    qvel[0], qvel[4] = BALL_V0, BALL_V0 / DEFAULT_FIELD.ball_radius
    return qpos, qvel


def mjx_scene(scene, batch: int, steps: int) -> dict:
    mx = mjx.put_model(scene.model)
    qpos, qvel = rolling_ball(scene)
    data = mjx.make_data(mx).replace(qpos=jnp.asarray(qpos), qvel=jnp.asarray(qvel),
                                     ctrl=jnp.asarray(scene.stand_ctrl))
    batched = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), data)
    step = jax.vmap(lambda d: mjx.step(mx, d))

    def run(d):
        d = jax.lax.fori_loop(0, steps, lambda _, x: step(x), d)
        return d.qpos, d.qvel[:, 0]

    compile_s, run_s, (qpos, ball_v) = compile_and_time(run, batched)
    seconds = steps * scene.model.opt.timestep
    return {"compile_s": compile_s, "run_s": run_s, "steps_per_s": batch * steps / run_s,
            "finite": bool(np.isfinite(np.asarray(qpos)).all()),
            "ball_decel": float(BALL_V0 - np.mean(np.asarray(ball_v))) / seconds}


def c_rollout(model: mujoco.MjModel, qpos: np.ndarray, ctrl: np.ndarray, steps: int,
              batch: int, qvel: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """(world-steps/s of ``mujoco.rollout`` on all CPU threads, final qvel (batch, nv))
    from ``qpos``/``qvel`` under constant ``ctrl``."""
    data = mujoco.MjData(model)
    data.qpos[:], data.ctrl[:] = qpos, ctrl
    if qvel is not None:
        data.qvel[:] = qvel
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    state0 = np.tile(state0, (batch, 1))
    controls = np.broadcast_to(ctrl, (batch, steps, model.nu)).copy()
    datas = [mujoco.MjData(model) for _ in range(os.cpu_count() or 1)]
    mj_rollout.rollout(model, datas, state0, controls[:, :2])  # thread pool warm-up
    t0 = time.perf_counter()
    states, _ = mj_rollout.rollout(model, datas, state0, controls)
    rate = batch * steps / (time.perf_counter() - t0)
    return rate, states[:, -1, 1 + model.nq : 1 + model.nq + model.nv]


def c_mujoco(world: WalkWorld, steps: int, batch: int) -> list[dict]:
    model = world.mj_model
    data = mujoco.MjData(model)
    data.qpos[:], data.ctrl[:] = world.stand_qpos, world.stand_ctrl
    mujoco.mj_forward(model, data)
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, nstep=steps)
    single = steps / (time.perf_counter() - t0)
    multi, _ = c_rollout(model, world.stand_qpos, world.stand_ctrl, steps, batch)
    return [
        {"engine": "C mj_step", "threads": 1, "batch": 1, "steps_per_s": single},
        {"engine": "C rollout", "threads": os.cpu_count() or 1, "batch": batch,
         "steps_per_s": multi},
    ]


def scene_rows(robots: list[int], sizes: list[int], steps: int, robot_contact: str,
               with_mjx: bool, settings: str) -> list[dict]:
    """Match scenes against the one-robot walk world at the same physics ``settings``
    (a name of ``SCENE_SETTINGS``)."""
    world = WalkWorld.create(SCENE_SETTINGS[settings])
    rows, base = [], {}
    engines = [("C rollout", None)] + [("mjx.step", b) for b in sizes if with_mjx]
    for engine, batch in engines:
        cpu_batch = batch or 64
        if engine == "C rollout":
            base[engine], _ = c_rollout(world.mj_model, world.stand_qpos, world.stand_ctrl,
                                        steps, cpu_batch)
        else:
            base[(engine, batch)] = mjx_raw(world, batch, steps)["steps_per_s"]
        ref = base[engine if batch is None else (engine, batch)]
        common = {"settings": settings, "engine": engine, "batch": cpu_batch}
        rows.append({"scene": "walk world", "robots": 1, **common, "steps_per_s": ref,
                     "robot_steps_per_s": ref, "vs_walk_world": 1.0})
        for n in robots:
            scene = build_scene(n, SCENE_SETTINGS[settings], robot_contact=robot_contact)
            if engine == "C rollout":
                qpos, qvel = rolling_ball(scene)
                rate, v_end = c_rollout(scene.model, qpos, scene.stand_ctrl, steps,
                                        cpu_batch, qvel)
                seconds = steps * scene.model.opt.timestep
                r = {"steps_per_s": rate,
                     "ball_decel": float(BALL_V0 - v_end[:, 0].mean()) / seconds}
            else:
                r = mjx_scene(scene, batch, steps)
            rows.append({"scene": f"match {robot_contact}", "robots": n, **common, **r,
                         "robot_steps_per_s": n * r["steps_per_s"],
                         "vs_walk_world": n * r["steps_per_s"] / ref})
            print_table(rows[-1:], SCENE_COLUMNS)
    return rows


SCENE_COLUMNS = ["scene", "settings", "robots", "engine", "batch", "compile_s", "steps_per_s",
                 "robot_steps_per_s", "vs_walk_world", "ball_decel", "finite"]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="out/bench/physics.json")
    parser.add_argument("--sizes", type=batch_sizes, default=None,
                        help="comma-separated batch sizes")
    parser.add_argument("--settings", default="fast", help="comma-separated: fast,accurate")
    parser.add_argument("--frames", type=int, default=20, help="8 ms control frames per run")
    parser.add_argument("--scenes", default="", help="robot counts of match scenes: 1,2,4,8")
    parser.add_argument("--robot-contact", default="torso_legs", help="none | torso | torso_legs")
    parser.add_argument("--scene-mjx", type=int, default=1, help="0: C MuJoCo only for scenes")
    parser.add_argument("--walk", type=int, default=1, help="0: skip the walk-env rows")
    parser.add_argument("--scene-settings", default="scene_fast",
                        help="comma-separated scene physics: " + ",".join(SCENE_SETTINGS))
    args = parser.parse_args(argv)
    for settings in args.scene_settings.split(","):
        if settings not in SCENE_SETTINGS:
            parser.error(f"--scene-settings: {settings!r} unknown; use {sorted(SCENE_SETTINGS)}")
    gpu = jax.default_backend() != "cpu"
    sizes = args.sizes or ([1024, 4096, 16384, 32768] if gpu else [64, 2048])
    rows = []
    for physics in (args.settings.split(",") if args.walk else []):
        world = WalkWorld.create(physics)
        steps = args.frames * world.substeps
        for batch in sizes:
            raw = mjx_raw(world, batch, steps)
            env = env_steps(physics, world, batch, args.frames)
            rows.append({"settings": physics, "batch": batch, "engine": "mjx.step", **raw})
            rows.append({"settings": physics, "batch": batch, "engine": "env.step", **env,
                         "env_vs_raw": env["steps_per_s"] / raw["steps_per_s"]})
            print_table(rows[-2:], ["settings", "engine", "batch", "compile_s", "run_s",
                                    "steps_per_s", "env_vs_raw", "finite"])
        for r in c_mujoco(world, 20 * steps, 64):
            rows.append({"settings": physics, **r})
    scene = []
    for settings in (args.scene_settings.split(",") if args.scenes else []):
        scene += scene_rows([int(n) for n in args.scenes.split(",")], sizes,
                            args.frames * 2, args.robot_contact, bool(args.scene_mjx), settings)
    if scene:
        print()
        print_table(scene, SCENE_COLUMNS)
        rows += scene
    print()
    print_table(rows, ["settings", "engine", "batch", "threads", "compile_s", "run_s",
                       "steps_per_s", "env_vs_raw", "finite"])
    write_report(args.out, "physics", rows, frames=args.frames)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
