"""One camera frame of closed-loop robots, stage by stage, per robot: for the one-robot
loop world (``eval/bench_loop.py``) and the physics match (``eval/bench_match.py
--profile``, the match's stages in ``aibojax.match.stage_profile``) alike, so that the
two are compared stage for stage.

The stages of a frame of W worlds of R robots each (every one vmapped over the worlds,
compiled apart, fed the outputs of the stage before it, computed once):

- render: every robot's camera image and its other sensors (``closed_loop._sense``);
- vision: the sensors' guards and every robot's vision (``perceive``);
- tick_after_vision: localization, belief, decision (``Agent.after_vision``);
- comm (the match only): hearing last frame's messages, composing and sending this
  frame's;
- referee (the match only): the referee's judgement, its teleports and the placed robots'
  fresh kinematics and controllers;
- motion: the motion controller, ``MOTION_FRAMES`` times a camera frame (timed once and
  multiplied: each motion frame is the same program);
- physics: the scene's MJX steps of one camera frame (``MOTION_FRAMES`` x
  ``substeps``) with the kinematics refreshed after each motion frame;
- frame: the whole frame as the loop runs it (its time against the stages' sum; its
  FLOPs count every loop body once).

Each row gives ms per camera frame of all W worlds, µs per robot and, from XLA's cost
analysis of the compiled stage, MFLOP and MB per robot per camera frame. XLA counts the
body of a loop once: the physics' FLOPs are one MJX step's (one solver and one line-search
iteration) times the steps of a frame, and the motion's one motion frame's times
``MOTION_FRAMES``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from aibojax.agent.sensors import camera_in_robot_frame
from aibojax.agent.tick import sanitized
from aibojax.benchmark import compile_aot, hlo_op_counts, time_compiled, xla_cost
from aibojax.sim import closed_loop as loop
from aibojax.sim import scenarios as sc
from aibojax.types import GameInfo
from aibojax.vision.pipeline import perceive

STAGES = ("render", "vision", "tick_after_vision", "comm", "referee", "motion", "physics",
          "frame")


def robot_stages(world: loop.LoopWorld, states: loop.LoopState, game
                 ) -> dict[str, tuple[Callable, tuple, int]]:
    """The robot stages of one frame of the batch ``states`` (leading axis W) with their
    inputs: name -> (function of one world, its batched arguments, times a frame runs it).
    ``game``: every robot's GameInfo, leading axes (W, R)."""
    agent = world.agent

    def sense(s):
        return loop._sense(world, s, s.key, loop.empty_inbox())[0]

    def vision(sensors):
        ok, sensors = jax.vmap(sanitized)(sensors)
        cam = jax.vmap(camera_in_robot_frame)(sensors.leg_joints, sensors.head_joints,
                                              sensors.gravity)
        return ok, sensors, jax.vmap(lambda im, c: perceive(im, c, agent.tables,
                                                            agent.pipeline))(sensors.image, cam)

    def after_vision(s, sensors, percepts, g, ok):
        return jax.vmap(agent.after_vision)(s.agents, sensors, percepts, g, ok)

    def motion(s):
        return loop.motion_targets(world, s.data, s.motion, s.command, s.agents.look,
                                   s.agents.look_valid)

    def physics(s):
        def motion_frame(_, d):
            d = jax.lax.fori_loop(0, world.scene.substeps,
                                  lambda _, x: mjx.step(world.mjx_model, x), d)
            return loop.refresh_kinematics(world, d)
        return jax.lax.fori_loop(0, loop.MOTION_FRAMES, motion_frame, s.data).qpos

    sensors = jax.jit(jax.vmap(sense))(states)
    ok, clean, percepts = jax.jit(jax.vmap(vision))(sensors)
    return {
        "render": (sense, (states,), 1),
        "vision": (vision, (sensors,), 1),
        "tick_after_vision": (after_vision, (states, clean, percepts, game, ok), 1),
        "motion": (motion, (states,), loop.MOTION_FRAMES),
        "physics": (physics, (states,), 1),
        "frame": (lambda s, g: loop.step(world, s, g)[0], (states, game), 1),
    }


def physics_step_cost(world: loop.LoopWorld, states: loop.LoopState) -> dict:
    """XLA's cost of the MJX steps of one camera frame of the batch: one step's (each
    loop body of the solver once) times ``MOTION_FRAMES`` x ``substeps``."""
    compiled, _ = compile_aot(jax.vmap(lambda d: mjx.step(world.mjx_model, d).qpos),
                              states.data)
    steps = loop.MOTION_FRAMES * world.scene.substeps
    return {k: v * steps for k, v in xla_cost(compiled).items()}


@dataclasses.dataclass
class StageProgram:
    """One compiled stage: its program, batched arguments, runs a frame, the robots of
    its batch and its row (``profile``; the times filled in by ``time_stages``)."""

    compiled: object
    args: tuple
    times: int
    robots: int
    row: dict


def compile_stages(stages: dict[str, tuple[Callable, tuple, int]], robots: int,
                   costs: dict[str, dict] | None = None, only: tuple[str, ...] | None = None,
                   progress=print) -> list[StageProgram]:
    """Every stage of ``stages`` (in ``STAGES`` order; ``only``: those named) compiled,
    with XLA's cost per robot per frame and the program's op counts in its row.
    ``robots``: robots in the batch; ``costs``: a stage's cost per frame {"flops",
    "bytes"} where XLA's count of its own program would miss loop iterations (the
    physics: ``physics_step_cost``)."""
    programs = []
    for name in (s for s in STAGES if s in stages and (only is None or s in only)):
        fn, args, times = stages[name]
        compiled, compile_s = compile_aot(jax.vmap(fn), *args)
        cost = (costs or {}).get(name) or {k: v * times for k, v in xla_cost(compiled).items()}
        counts = hlo_op_counts(compiled.as_text())
        row = {"stage": name, "mflop_per_robot": cost["flops"] / robots / 1e6,
               "mbyte_per_robot": cost["bytes"] / robots / 1e6, "compile_s": compile_s,
               **{k: counts[k] for k in ("ops", "while", "gather", "scatter", "sort")}}
        programs.append(StageProgram(compiled, args, times, robots, row))
        progress(f"  {name}: compiled in {compile_s:.0f} s")
    return programs


def time_stages(programs: list[StageProgram], rounds: int = 3, repeats: int = 2) -> None:
    """Fill in each program's ms per camera frame of its batch and µs per robot: the best
    of ``rounds`` rounds, each timing every program in turn (``repeats`` runs), so that a
    shared machine's changing load falls on all of them alike."""
    best = [np.inf] * len(programs)
    for _ in range(rounds):
        for i, p in enumerate(programs):
            best[i] = min(best[i], time_compiled(p.compiled, *p.args, repeats=repeats)[0])
    for p, run_s in zip(programs, best, strict=True):
        p.row |= {"ms_per_frame": 1e3 * run_s * p.times,
                  "us_per_robot": 1e6 * run_s * p.times / p.robots}


def profile(stages: dict[str, tuple[Callable, tuple, int]], robots: int,
            costs: dict[str, dict] | None = None, only: tuple[str, ...] | None = None,
            rounds: int = 3, progress=print) -> list[dict]:
    """One row per stage (``compile_stages``, ``time_stages``): ms per camera frame of the
    batch, µs, MFLOP and MB per robot per frame, compile s and op counts."""
    programs = compile_stages(stages, robots, costs, only, progress)
    time_stages(programs, rounds)
    return [p.row for p in programs]


def scenario_states(world: loop.LoopWorld, cfg: sc.ScenarioConfig, worlds: int
                    ) -> loop.LoopState:
    """(W,) loop states at the scenario's starts (MJX data, or on ``cfg.physics``
    "mujoco" C MuJoCo's kinematics)."""
    qpos, _, _ = sc.initial_qpos(world, cfg)
    qpos = np.resize(qpos, (worlds, qpos.shape[1])).astype(np.float32)
    strategies = jax.tree.map(lambda x: x[None], sc._player(cfg)[1])
    keys = jax.random.split(jax.random.key(0), worlds)
    if cfg.physics == "mujoco":
        physics = loop.MujocoPhysics(world)
        kin = physics.kinematics(physics.start(qpos, np.zeros((worlds, world.scene.model.nv))))
        init = jax.jit(jax.vmap(lambda k, d: loop.init_robots(world, k, d, strategies)))
        return init(keys, kin)
    init = jax.jit(jax.vmap(lambda k, q: loop.init_state(world, k, q, strategies)))
    return init(keys, jnp.asarray(qpos))


def loop_game(num_robots: int, worlds: int, time: jax.Array) -> GameInfo:
    """GameInfo of ``worlds`` one-team worlds of ``num_robots`` at ``time`` (W,) s
    (leading axes (W, R))."""
    shape = (worlds, num_robots)
    return GameInfo(time=jnp.broadcast_to(time[:, None], shape),
                    own_score=jnp.zeros(shape, jnp.int32), opp_score=jnp.zeros(shape, jnp.int32),
                    attack_sign=jnp.ones(shape), player_index=jnp.ones(shape, jnp.int32),
                    seed=jnp.zeros(shape, jnp.uint32))

