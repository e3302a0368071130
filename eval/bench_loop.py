"""Closed-loop throughput: simulated robot-seconds per wall-second of one ERS-7 per world
with every stage real (render, vision at 30 Hz, localization, belief and decision,
motion at 125 Hz, MJX physics), at several batch sizes, compile apart; with a per-stage
profile (each stage alone on the same batch) and the physics-only scene as the baseline
in the same run.

    python eval/bench_loop.py --out out/bench/loop.json             # CPU sizes, C MuJoCo
    python eval/bench_loop.py --batches 256,1024,4096 --frames 30   # GPU sizes, MJX

    python eval/bench_loop.py --tick-profile --batches 256           # the tick, by sub-stage
    python eval/bench_loop.py --tick-profile --physics mjx --batches 4096

``--tick-profile`` times each sub-stage of the robot tick alone on the same batch
(vision, the non-finite guards, the observation adapter, localization and its motion
update, sensor update and estimate, the belief input, the world model's update, the
decision, and the whole tick after vision), jitted and vmapped, compile apart, with the
optimized program's op counts (a GPU launches about one kernel per op).

Vision is timed whole, from each robot's own camera pose: a stage whose outputs go
unused is removed by XLA, so timing only the ball (as this benchmark once did) leaves
the landmarks, obstacles and lines out of "vision" and put them into "tick after
vision" when that was the difference of the whole tick and vision (it is now timed
apart, ``Agent.after_vision``).

On the CPU the loop runs its C MuJoCo path (``closed_loop.MujocoPhysics``: robot ticks and
controller jitted over the batch, physics on CPU threads) and the physics-only baseline
is ``mujoco.rollout`` of the same scene; on an accelerator both are MJX.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import sys

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx
from mujoco import rollout as mj_rollout

from aibojax.agent.belief_input import belief_input
from aibojax.agent.sensors import camera_in_robot_frame
from aibojax.agent.tick import sanitized
from aibojax.benchmark import (
    batch_sizes,
    compile_and_time,
    compile_aot,
    hlo_op_counts,
    print_table,
    time_compiled,
    write_report,
)
from aibojax.localization.from_vision import observations_from_vision
from aibojax.sim import closed_loop as loop
from aibojax.sim import scenarios as sc
from aibojax.sim import stage_profile
from aibojax.types import GameInfo
from aibojax.vision.pipeline import perceive


def _game(state):
    return GameInfo(time=state.time[None], own_score=jnp.zeros(1, jnp.int32),
                    opp_score=jnp.zeros(1, jnp.int32), attack_sign=jnp.ones(1),
                    player_index=jnp.ones(1, jnp.int32), seed=jnp.zeros(1, jnp.uint32))


def full_loop(world, states, frames):
    def run(state):
        def body(s, _):
            return loop.step(world, s, _game(s))[0], None
        final = jax.lax.scan(body, state, None, length=frames)[0]
        # Depend on everything the loop computes, so that XLA removes none of it.
        return jnp.sum(final.data.qpos) + jnp.sum(final.command.speed) + jnp.sum(
            jax.tree.leaves(final.agents.belief)[0])
    return jax.vmap(run)(states)


def physics_only(world, states, frames):
    steps = frames * loop.MOTION_FRAMES * world.scene.substeps

    def run(data):
        d = jax.lax.fori_loop(0, steps, lambda _, d: mjx.step(world.mjx_model, d), data)
        return jnp.sum(d.qpos)
    return jax.vmap(run)(states.data)


def mujoco_loop(world, cfg, batch, frames):
    """(seconds of the timed run, compile seconds) of the C MuJoCo path: a first run of
    one frame compiles, then ``frames`` frames are timed."""
    import time

    one = dataclasses.replace(cfg, worlds=batch, seconds=sc.frame_period())
    t0 = time.perf_counter()
    sc.run(one, world, progress=False)
    compile_s = time.perf_counter() - t0
    timed = dataclasses.replace(cfg, worlds=batch, seconds=frames * sc.frame_period())
    t0 = time.perf_counter()
    sc.run(timed, world, progress=False)
    return time.perf_counter() - t0, compile_s


def mujoco_physics_only(world, batch, frames):
    """Seconds of C MuJoCo rollouts of the scene standing, the loop's physics steps."""
    import time

    physics = loop.MujocoPhysics(world)
    qpos = np.tile(world.scene.stand_qpos, (batch, 1))
    phys = physics.start(qpos, np.zeros((batch, world.scene.model.nv)))
    ctrl = np.tile(world.scene.stand_ctrl, (batch, world.scene.substeps, 1))
    t0 = time.perf_counter()
    for _ in range(frames * loop.MOTION_FRAMES):
        phys = mj_rollout.rollout(physics.model, physics.datas, phys, ctrl,
                                  persistent_pool=True)[0][:, -1]
    return time.perf_counter() - t0






def tick_inputs(world, states, images):
    """Every input of the tick's sub-stages, one robot per world (leading axis B): the
    sanitized sensors, their flag, the agent states, game infos, this frame's percepts
    and what each sub-stage hands the next (computed once, jitted)."""
    agent = world.agent

    def one(s, im):
        sensors, _ = loop._sense(world, s, s.key, loop.empty_inbox())
        sensors = jax.tree.map(lambda x: x[0], sensors).replace(image=im)
        ok, sensors = sanitized(sensors)
        cam = camera_in_robot_frame(sensors.leg_joints, sensors.head_joints, sensors.gravity)
        percepts = perceive(sensors.image, cam, agent.tables, agent.pipeline)
        state = jax.tree.map(lambda x: x[0], s.agents)
        game = jax.tree.map(lambda x: x[0], _game(s))
        obs = observations_from_vision(percepts)
        _, k_move, k_sense = jax.random.split(state.key, 3)
        _, pose, _ = agent._localize(state.loc, sensors, obs, k_move, k_sense)
        seen = belief_input(percepts, game.time, pose, jnp.float32(1.0), state.team,
                            sensors.chin)
        belief = agent.player.sense(state.belief, seen, sensors.inbox)
        command = agent.player.decide(state.strategy, belief, game)
        return dict(state=state, sensors=sensors, ok=ok, game=game, percepts=percepts,
                    obs=obs, pose=pose, seen=seen, belief=belief, command=command)
    return jax.jit(jax.vmap(one))(states, images)


def tick_stages(world):
    """The tick after vision and its sub-stages, each ``f(inputs) -> outputs`` on one
    robot of ``tick_inputs`` (vmap them), in the order ``Agent.after_vision`` runs them,
    with vision (which comes before it) and the localizer's three calls apart."""
    agent = world.agent

    def keys(x):
        return jax.random.split(x["state"].key, 3)[1:]

    def guards(x):
        ok, sensors = sanitized(x["sensors"])
        return ok, sensors.replace(image=None)  # the image passes through untouched

    def vision(x):
        s = x["sensors"]
        cam = camera_in_robot_frame(s.leg_joints, s.head_joints, s.gravity)
        return perceive(s.image, cam, agent.tables, agent.pipeline)

    stages = {
        "vision": vision,
        "guards": guards,
        "observations": lambda x: observations_from_vision(x["percepts"]),
        "localization": lambda x: agent._localize(x["state"].loc, x["sensors"], x["obs"],
                                                  *keys(x)),
    }
    loc = agent.localizer
    if loc is not None:
        stages |= {
            "loc.motion_update": lambda x: loc.motion_update(x["state"].loc,
                                                           x["sensors"].odometry, keys(x)[0]),
            "loc.sensor_update": lambda x: loc.sensor_update(x["state"].loc, x["obs"],
                                                           keys(x)[1]),
            "loc.estimate": lambda x: loc.estimate(x["state"].loc),
        }
    return stages | {
        "belief_input": lambda x: belief_input(x["percepts"], x["game"].time, x["pose"],
                                               jnp.float32(1.0), x["state"].team,
                                               x["sensors"].chin),
        "sense": lambda x: agent.player.sense(x["state"].belief, x["seen"],
                                              x["sensors"].inbox),
        "decide": lambda x: agent.player.decide(x["state"].strategy, x["belief"], x["game"]),
        "after_vision": lambda x: agent.after_vision(x["state"], x["sensors"], x["percepts"],
                                                     x["game"], x["ok"]),
    }


def tick_profile(world, states, images) -> list[dict]:
    """One row per sub-stage of the tick after vision on the batch: ms per camera frame
    of the whole batch, compile s, and the optimized program's op counts
    (``benchmark.hlo_op_counts``; on a GPU an op is a kernel launch)."""
    inputs = tick_inputs(world, states, images)
    batch = int(states.time.shape[0])
    rows = []
    for name, fn in tick_stages(world).items():
        compiled, compile_s = compile_aot(jax.vmap(fn), inputs)
        run_s, _ = time_compiled(compiled, inputs, repeats=3)
        rows.append({"batch": batch, "stage": name, "ms_per_frame": 1e3 * run_s,
                     "us_per_robot": 1e6 * run_s / batch, "compile_s": compile_s,
                     **hlo_op_counts(compiled.as_text())})
    return rows




def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", type=batch_sizes, default="1,4,16",
                    help="comma-separated batch sizes")
    ap.add_argument("--frames", type=int, default=10, help="camera frames per timed run")
    ap.add_argument("--out", default="out/bench/loop.json")
    ap.add_argument("--physics", default="auto", choices=("auto", "mjx", "mujoco"))
    ap.add_argument("--tick-profile", action="store_true",
                    help="only profile the tick after vision, sub-stage by sub-stage")
    args = ap.parse_args(argv)
    physics = args.physics if args.physics != "auto" else (
        "mujoco" if jax.default_backend() == "cpu" else "mjx")
    cfg = sc.ScenarioConfig(name="striker", worlds=8, physics=physics)
    world = sc.make_world(cfg)
    period = sc.frame_period()
    if args.tick_profile:
        return tick_main(world, cfg, args)
    rows = []
    for batch in args.batches:
        states = stage_profile.scenario_states(world, cfg, batch)
        sim_s = batch * args.frames * period
        if physics == "mjx":
            c_loop, t_loop, _ = compile_and_time(
                functools.partial(full_loop, world, frames=args.frames), states)
            c_phys, t_phys, _ = compile_and_time(
                functools.partial(physics_only, world, frames=args.frames), states)
        else:
            t_loop, c_loop = mujoco_loop(world, cfg, batch, args.frames)
            t_phys, c_phys = mujoco_physics_only(world, batch, args.frames), 0.0
        # The robot stages as the match's profile times them (aibojax.sim.stage_profile).
        stages = stage_profile.robot_stages(world, states,
                                            stage_profile.loop_game(1, batch, states.time))
        timed = {r["stage"]: r["ms_per_frame"] / 1e3 for r in stage_profile.profile(
            stages, batch, only=("render", "vision", "tick_after_vision", "motion"),
            progress=lambda _: None)}
        per_frame = {  # seconds per camera frame of the whole batch
            "render": timed["render"], "vision": timed["vision"],
            "agent_after_vision": timed["tick_after_vision"], "motion": timed["motion"],
            "physics": t_phys / args.frames,
        }
        rows.append({
            "batch": batch, "physics": physics, "compile_s": c_loop, "loop_s": t_loop,
            "robot_s_per_s": sim_s / t_loop, "physics_only_robot_s_per_s": sim_s / t_phys,
            "loop_vs_physics": t_phys / t_loop,
            **{f"{k}_ms_per_frame": 1e3 * v for k, v in per_frame.items()},
            "physics_compile_s": c_phys,
        })
        print_table(rows[-1:], list(rows[-1].keys()))
    print()
    print_table(rows, ["batch", "robot_s_per_s", "physics_only_robot_s_per_s", "loop_vs_physics",
                       "render_ms_per_frame", "vision_ms_per_frame",
                       "agent_after_vision_ms_per_frame", "motion_ms_per_frame",
                       "physics_ms_per_frame", "compile_s"])
    write_report(args.out, "loop", rows, frames=args.frames, frame_period_s=period)
    return 0


TICK_COLUMNS = ("batch", "stage", "ms_per_frame", "us_per_robot", "compile_s", "ops", "fusion",
                "while", "sort", "gather", "scatter")


def tick_main(world, cfg, args) -> int:
    """``--tick-profile``: the sub-stage table at each batch size, written to ``--out``."""
    rows = []
    for batch in args.batches:
        states = stage_profile.scenario_states(world, cfg, batch)
        images = jax.jit(jax.vmap(lambda s: loop._sense(world, s, s.key, loop.empty_inbox())[0]
                                  .image[0]))(states)
        batch_rows = tick_profile(world, states, images)
        print_table(batch_rows, TICK_COLUMNS)
        rows += batch_rows
    write_report(args.out, "loop_tick", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
