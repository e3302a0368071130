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

``--per-robot 8`` compares what MJX physics costs per robot in the one-robot scene (the
closed loop's, ``scene_fast``) and in the 8-robot match scene (``scene_cg``, the match's
MJX settings) at the same number of robots: 8 one-robot worlds against one match world
(``--per-robot 4096``: 4,096 against 512). Each row gives the model's structure (nv;
contacts, constraint rows by kind and entries of the dense constraint Jacobian nefc x nv,
per world and per robot; beside them the contacts and rows C MuJoCo has after the run,
only those that act; solver, iterations, line-search iterations, mass matrix dense or
sparse), XLA's cost estimate of one step (FLOPs and bytes per robot; XLA counts each loop
body once, so one solver iteration and one line-search iteration), the compiled
program's kernels, and the run time per robot-step; ``vs_one_robot`` is the per-robot
time over the one-robot scene's, same run (every program timed once per round in turn,
best of 5 rounds). ``--variants`` picks the MJX options compared: ``default`` (the scenes
as built), ``all_contacts`` (no ``mjx_contacts`` limit), ``dense_m`` (a dense mass
matrix), ``no_frictionloss`` (the joints' dry friction off: one constraint row per joint
less; this one changes the physics, it only says what those rows cost).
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
from mujoco.mjx._src import constraint, support
from tqdm import tqdm

from aibojax.benchmark import (
    batch_sizes,
    compile_and_time,
    compile_aot,
    hlo_op_counts,
    print_table,
    time_compiled,
    write_report,
    xla_cost,
)
from aibojax.field import DEFAULT_FIELD
from aibojax.motion.walk import DEFAULT_VECTOR
from aibojax.sim.scene import SCENE_SETTINGS, Scene, build_scene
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


def rolling_ball_batch(scene, batch: int):
    """(MJX model, ``batch`` copies of the ``rolling_ball`` state as mjx.Data, the
    vmapped ``mjx.step``)."""
    mx = mjx.put_model(scene.model)
    qpos, qvel = rolling_ball(scene)
    data = mjx.make_data(mx).replace(qpos=jnp.asarray(qpos), qvel=jnp.asarray(qvel),
                                     ctrl=jnp.asarray(scene.stand_ctrl))
    batched = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), data)
    return mx, batched, jax.vmap(lambda d: mjx.step(mx, d))


def mjx_scene(scene, batch: int, steps: int) -> dict:
    _, batched, step = rolling_ball_batch(scene, batch)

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


# The two scenes of --per-robot: the closed loop's one-robot scene at its physics and the
# match scene at the settings of the match's MJX path (aibojax.match.physics.PATH_SETTINGS).
PER_ROBOT_SCENES = ((1, "scene_fast"), (8, "scene_cg"))
VARIANTS = ("default", "all_contacts", "dense_m", "no_frictionloss")


def variant_scene(robots: int, settings: str, variant: str) -> Scene:
    """The scene of ``robots`` robots at ``settings`` with one MJX option changed."""
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r} unknown; use one of {VARIANTS}")
    scene = build_scene(robots, SCENE_SETTINGS[settings],
                        mjx_contacts=None if variant == "all_contacts" else "auto")
    if variant == "dense_m":
        scene.model.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
    if variant == "no_frictionloss":
        scene.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_FRICTIONLOSS)
    return scene


def per_robot_row(scene: Scene, settings: str, variant: str, worlds: int,
                  steps: int) -> tuple[dict, object, object]:
    """Structure and XLA cost per robot of ``steps`` MJX steps of ``worlds`` worlds of
    ``scene`` from the standing state, the ball rolling; with the compiled program and its
    input for the timing."""
    mx, batched, step = rolling_ball_batch(scene, worlds)
    qpos, qvel = rolling_ball(scene)
    data = jax.tree.map(lambda x: x[0], batched)

    def run(d):
        return jax.lax.fori_loop(0, steps, lambda _, x: step(x), d).qpos

    compiled, compile_s = compile_aot(run, batched)
    cost = xla_cost(compiled)
    m, n = scene.model, scene.num_robots
    nefc, nv = data._impl.efc_J.shape
    _, frictionloss_rows, limit_rows, contact_rows = constraint.counts(
        np.asarray(data._impl.efc_type))
    c_data = mujoco.MjData(m)  # C MuJoCo keeps only the rows that act: what MJX could keep
    c_data.qpos[:], c_data.qvel[:], c_data.ctrl[:] = qpos, qvel, scene.stand_ctrl
    mujoco.mj_step(m, c_data, nstep=steps)
    robots = worlds * n
    row = {
        "scene": f"{n} robot{'s' if n > 1 else ''}", "variant": variant, "settings": settings,
        "worlds": worlds, "robots": robots, "steps": steps, "nv": nv,
        "ncon": int(data._impl.contact.dist.size), "nefc": nefc,
        "frictionloss_rows": int(frictionloss_rows), "limit_rows": int(limit_rows),
        "contact_rows": int(contact_rows), "c_ncon": int(c_data.ncon), "c_nefc": int(c_data.nefc),
        "efc_J_per_robot": nefc * nv // n,
        "solver": mujoco.mjtSolver(m.opt.solver).name[6:].lower(),
        "iterations": int(m.opt.iterations), "ls_iterations": int(m.opt.ls_iterations),
        "mass_matrix": "sparse" if support.is_sparse(mx) else "dense",
        "mflop_per_robot_step": cost["flops"] / robots / 1e6,
        "mbyte_per_robot_step": cost["bytes"] / robots / 1e6,
        "kernels": hlo_op_counts(compiled.as_text())["ops"], "compile_s": compile_s,
    }
    return row, compiled, batched


def per_robot_rows(robots: int, variants: list[str], steps: int, rounds: int = 5) -> list[dict]:
    """``per_robot_row`` of each scene of ``PER_ROBOT_SCENES`` and variant at ``robots``
    robots in all, then the run time per robot-step: the best of ``rounds`` rounds that
    time every program once in turn (on a shared machine the load then weighs on all
    alike), and as a ratio of the one-robot scene's default."""
    built = []
    for n, settings in PER_ROBOT_SCENES:
        if robots % n:
            raise ValueError(f"--per-robot {robots}: must be a multiple of {n}")
        for variant in variants:
            if variant == "dense_m" and n == 1:
                continue  # nv = 29: MJX's mass matrix is dense already
            built.append(per_robot_row(variant_scene(n, settings, variant), settings,
                                       variant, robots // n, steps))
            print_table([built[-1][0]], PER_ROBOT_COLUMNS[:-3])
    best = [float("inf")] * len(built)
    for _ in tqdm(range(rounds), desc="timing rounds"):
        for i, (_, compiled, batched) in enumerate(built):
            run_s, qpos_end = time_compiled(compiled, batched, repeats=1)
            best[i] = min(best[i], run_s)
            built[i][0]["finite"] = bool(np.isfinite(np.asarray(qpos_end)).all())
    rows = [row for row, _, _ in built]
    for row, run_s in zip(rows, best, strict=True):
        row["us_per_robot_step"] = 1e6 * run_s / (row["steps"] * row["robots"])
        row["vs_one_robot"] = row["us_per_robot_step"] / rows[0]["us_per_robot_step"]
    return rows


PER_ROBOT_COLUMNS = ["scene", "variant", "settings", "worlds", "nv", "ncon", "nefc",
                     "frictionloss_rows", "limit_rows", "contact_rows", "c_ncon", "c_nefc",
                     "efc_J_per_robot", "solver", "iterations", "ls_iterations", "mass_matrix",
                     "mflop_per_robot_step", "mbyte_per_robot_step", "kernels", "compile_s",
                     "us_per_robot_step", "vs_one_robot", "finite"]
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
    parser.add_argument("--per-robot", type=batch_sizes, default=None,
                        help="comma-separated robot counts (multiples of 8) for the per-robot "
                             "comparison of the one-robot and the match scene")
    parser.add_argument("--variants", default="default,all_contacts",
                        help="comma-separated MJX variants for --per-robot: " + ",".join(VARIANTS))
    args = parser.parse_args(argv)
    variants = args.variants.split(",")
    for v in variants:
        if v not in VARIANTS:
            parser.error(f"--variants: {v!r} unknown; use {list(VARIANTS)}")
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
    for robots in args.per_robot or []:
        if robots % 8:
            parser.error(f"--per-robot: {robots} is not a multiple of 8")
        per_robot = per_robot_rows(robots, variants, args.frames * 2)
        print()
        print_table(per_robot, PER_ROBOT_COLUMNS)
        rows += per_robot
    if scene:
        print()
        print_table(scene, SCENE_COLUMNS)
        rows += scene
    if any("engine" in r for r in rows):
        print()
        print_table([r for r in rows if "engine" in r],
                    ["settings", "engine", "batch", "threads", "compile_s", "run_s",
                     "steps_per_s", "env_vs_raw", "finite"])
    write_report(args.out, "physics", rows, frames=args.frames)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
