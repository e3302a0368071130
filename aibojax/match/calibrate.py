"""Measurements in physics for the abstract engine's calibration table.

Every trial runs the match's motion controller (``learned_controller``) on the one-robot
field scene with the match scene's calibrated ERS-7 servos through C MuJoCo
(``aibojax.sim.skill_eval``): one 8 ms motion frame per controller step. Functions take
a NumPy generator and a number of worlds and return NumPy samples; times in s,
distances in m, angles in rad. ``eval/calibrate_match.py`` turns them into
``assets/match_calibration.json`` (``aibojax.match.calibration``).
"""

from __future__ import annotations

import functools
import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import rollout as mj_rollout

from aibojax.match import abstract
from aibojax.match import ball as balllib
from aibojax.match import calibration as cal
from aibojax.match import robots as rb
from aibojax.match.abstract import MatchSimulator
from aibojax.motion import skills as sk
from aibojax.motion.controller import MotionController, idle_command, learned_controller
from aibojax.robot import constants as C
from aibojax.sim.scene import BALL_QPOS, Scene, build_scene
from aibojax.sim.skill_eval import (
    QPOS0,
    body_pose,
    initial_states,
    place_fallen,
    place_robot_behind_ball,
    run_controller,
    upright,
    yaw_of,
)
from aibojax.strategy import behaviors as bh
from aibojax.types import Command

KICK_FRAMES = 375  # 3 s: every kicked ball has stopped
# Where the ball lies for kicks without a ready point of their own: under the chin.
DEFAULT_READY = sk.BALL_READY[sk.GRAB]
# A field corner: robots walking from the centre for a few seconds never reach it.
OUT_OF_THE_WAY = (2.6, 1.7)
FALL_POSES = cal.FALL_POSES


@functools.cache
def setup() -> tuple[Scene, MotionController]:
    """The one-robot scene (calibrated servos) and the match's controller."""
    return build_scene(1), learned_controller()


def _ball_xy(qs: np.ndarray) -> np.ndarray:
    return qs[..., BALL_QPOS.start:BALL_QPOS.start + 2]


def kick_trials(kick: int, rng: np.random.Generator, worlds: int) -> dict:
    """Kick ``kick`` (index into ``skills.KICK_NAMES``) with the ball at its ready point
    (jittered 1 cm, robot yaw 3 deg). Returns {travel (W,) m, angle (W,) rad of the
    ball's displacement relative to the robot's heading, peak_speed (W,) m/s}."""
    scene, ctl = setup()
    bx, by = sk.BALL_READY.get(kick, DEFAULT_READY)
    qpos = place_robot_behind_ball(scene, rng, worlds, bx, by)
    start, idle = idle_command(kick=kick), idle_command()
    qs, _, _ = run_controller(scene, ctl, initial_states(scene, qpos),
                              lambda f: start if f == 0 else idle, KICK_FRAMES)
    ball = _ball_xy(qs)
    delta = ball[:, -1] - _ball_xy(qpos)
    yaw0 = yaw_of(qpos[:, None, scene.robot_qpos(0)])[:, 0]
    angle = np.angle(np.exp(1j * (np.arctan2(delta[:, 1], delta[:, 0]) - yaw0)))
    speed = np.linalg.norm(np.diff(ball, axis=1), axis=-1) / C.CONTROL_DT
    return {"travel": np.hypot(delta[:, 0], delta[:, 1]), "angle": angle,
            "peak_speed": speed.max(axis=1)}


def getup_times(pose: str, rng: np.random.Generator, worlds: int, seconds: float = 8.0
                ) -> np.ndarray:
    """(W,) s until the robot dropped in fall ``pose`` stands and stays standing to the
    end of the trial; inf for worlds that never do."""
    scene, ctl = setup()
    qpos = place_fallen(scene, rng, worlds, pose)
    frames = int(round(seconds / C.CONTROL_DT))
    qs, _, _ = run_controller(scene, ctl, initial_states(scene, qpos),
                              lambda f: idle_command(), frames)
    up = upright(qs[:, :, scene.robot_qpos(0)])
    # first frame from which it is upright to the end
    stays = np.flip(np.logical_and.accumulate(np.flip(up, 1), axis=1), 1)
    first = np.argmax(stays, axis=1)
    return np.where(stays.any(axis=1), (first + 1) * C.CONTROL_DT, np.inf)


def turn_rate(rng: np.random.Generator, worlds: int, seconds: float = 3.0) -> np.ndarray:
    """(W,) rad/s turning in place at full turn command, over the trial's last 2 s."""
    scene, ctl = setup()
    qpos = place_robot_behind_ball(scene, rng, worlds, 2.0, 1.5)  # ball out of the way
    frames = int(round(seconds / C.CONTROL_DT))
    turn = idle_command(turn=1.0)
    qs, _, _ = run_controller(scene, ctl, initial_states(scene, qpos), lambda f: turn, frames)
    yaw = yaw_of(qs[:, :, scene.robot_qpos(0)])
    last = int(round(2.0 / C.CONTROL_DT))
    return (yaw[:, -1] - yaw[:, -last]) / (last * C.CONTROL_DT)


def walk_speeds(rng: np.random.Generator, worlds: int, seconds: float = 3.0) -> dict:
    """{forward, backward, side: (W,) m/s} walked at full command straight ahead,
    straight back and to the left, over the trial's last 2 s (the start-up excluded)."""
    scene, ctl = setup()
    frames = int(round(seconds / C.CONTROL_DT))
    last = int(round(2.0 / C.CONTROL_DT))
    out = {}
    for name, direction in (("forward", 0.0), ("backward", np.pi), ("side", np.pi / 2)):
        qpos = place_robot_behind_ball(scene, rng, worlds, 2.5, 1.5)  # ball out of the way
        walk = idle_command(direction=direction, speed=1.0)
        qs, _, _ = run_controller(scene, ctl, initial_states(scene, qpos), lambda f, w=walk: w,
                                  frames)
        xy = qs[:, :, scene.robot_qpos(0)][:, :, :2]
        out[name] = np.linalg.norm(xy[:, -1] - xy[:, -last], axis=1) / (last * C.CONTROL_DT)
    return out


def ball_roll(speeds: np.ndarray, seconds: float = 8.0) -> np.ndarray:
    """(N,) m the ball rolls when set rolling (without slip) at ``speeds`` (N,) m/s along
    +x from (-2.5, -1.5), the robot standing at the origin."""
    scene, ctl = setup()
    n = len(speeds)
    qpos = place_robot_behind_ball(scene, np.random.default_rng(0), n, 0.0, 0.0, jitter=0.0,
                                   yaw_jitter_deg=0.0)
    qpos[:, BALL_QPOS.start:BALL_QPOS.start + 2] = (-2.5, -1.5)
    state = initial_states(scene, qpos)
    m = scene.model
    qvel = state[:, QPOS0 + m.nq:QPOS0 + m.nq + m.nv]
    r = m.geom("ball").size[0]
    qvel[:, 0], qvel[:, 4] = speeds, speeds / r  # rolling: omega_y = v / r
    qs, _, _ = run_controller(scene, ctl, state, lambda f: idle_command(),
                              int(round(seconds / C.CONTROL_DT)))
    return np.linalg.norm(_ball_xy(qs[:, -1]) - _ball_xy(qpos), axis=1)


def _placed(scene: Scene, poses: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """(W, nq) qpos: the robot standing at ``poses`` (W, 3), the ball at (W, 2)."""
    rq = scene.robot_qpos(0)
    qpos = np.tile(scene.stand_qpos, (len(poses), 1))
    qpos[:, rq.start:rq.start + 2] = poses[:, :2]
    half = poses[:, 2] / 2
    qpos[:, rq.start + 3:rq.start + 7] = np.stack(
        [np.cos(half), 0 * half, 0 * half, np.sin(half)], 1)
    qpos[:, BALL_QPOS.start:BALL_QPOS.start + 2] = ball
    return qpos


def drive(qpos: np.ndarray, decide, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Run W worlds of the one-robot scene for ``frames`` 8 ms frames, each world with
    its own command: ``decide(pose (W, 3), ball (W, 2))`` (true pose x, y, yaw and ball,
    NumPy) gives a batched ``Command`` once per 32 ms camera frame, as the match renews
    commands. The servos act on the targets ``scene.latency_frames`` frames late, as in
    the match. Returns (poses (W, frames + 1, 3), ball (W, frames + 1, 2)), from the
    start."""
    scene, ctl = setup()
    worlds = len(qpos)
    rq = scene.robot_qpos(0)
    state = initial_states(scene, qpos)
    step = jax.jit(jax.vmap(ctl.step, in_axes=(0, 0, 0, None, None)))
    motion = jax.tree.map(lambda x: jnp.broadcast_to(x, (worlds, *x.shape)), ctl.init())
    datas = [mujoco.MjData(scene.model) for _ in range(os.cpu_count() or 1)]
    ctrl = np.tile(scene.stand_ctrl, (worlds, scene.substeps, 1))
    pending = [np.tile(scene.stand_ctrl, (worlds, 1))] * scene.latency_frames
    poses, balls = [], []
    for f in range(frames + 1):
        q = state[:, QPOS0:QPOS0 + scene.model.nq]
        pose = body_pose(q[:, rq])
        poses.append(np.stack([pose[:, 0, 3], pose[:, 1, 3],
                               np.arctan2(pose[:, 1, 0], pose[:, 0, 0])], 1))
        balls.append(_ball_xy(q).copy())
        if f == frames:
            break
        if f % 4 == 0:
            cmd = decide(poses[-1], balls[-1])
        motion, target, _ = step(motion, cmd, jnp.asarray(pose, jnp.float32),
                                 jnp.zeros(2), jnp.bool_(False))
        pending.append(np.asarray(target)[:, :17])
        ctrl[:] = pending.pop(0)[:, None]
        states, _ = mj_rollout.rollout(scene.model, datas, state, ctrl, persistent_pool=True)
        state = states[:, -1]
    return np.stack(poses, 1), np.stack(balls, 1)


def _commands(direction, speed, turn) -> Command:
    """A batched walk ``Command`` from (W,) arrays."""
    return jax.vmap(lambda d, s, t: idle_command(direction=d, speed=s, turn=t))(
        jnp.asarray(direction, jnp.float32), jnp.asarray(speed, jnp.float32),
        jnp.asarray(turn, jnp.float32))


def pursuit(rng: np.random.Generator, worlds: int, seconds: float = 8.0
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The time-to-ball trials: robots at ``calibration.pursuit_starts`` walk to the ball
    with ``calibration.pursuit_command`` from the true pose. Returns (time to bring the
    torso within ``calibration.REACH`` of the ball (W,) s, inf when not within the trial;
    poses (W, F, 3); ball (W, F, 2)) with F the 8 ms frames of the trial."""
    scene, _ = setup()
    starts, ball = cal.pursuit_starts(rng, worlds)

    def decide(pose, ball_xy):
        return _commands(*cal.pursuit_command(pose, ball_xy))

    poses, balls = drive(_placed(scene, starts, ball), decide, int(round(seconds / C.CONTROL_DT)))
    near = np.linalg.norm(poses[..., :2] - balls, axis=-1) < cal.REACH
    reached = np.where(near.any(1), np.argmax(near, 1) * C.CONTROL_DT, np.inf)
    return reached, poses, balls


def time_to_ball(rng: np.random.Generator, worlds: int, seconds: float = 8.0) -> np.ndarray:
    """(W,) s of ``pursuit``: time to bring the torso within ``calibration.REACH`` of the
    ball; inf when not within the trial."""
    return pursuit(rng, worlds, seconds)[0]


def walk_response(directions, speeds, turns, rng: np.random.Generator, worlds: int,
                  seconds: float = 3.0, settle: float = 1.0) -> np.ndarray:
    """(D, S, T, 3) mean robot-frame velocity (vx, vy m/s) and yaw rate (rad/s) walked
    at every constant command (direction rad, speed fraction, turn fraction) of the grid
    ``directions`` (D,) x ``speeds`` (S,) x ``turns`` (T,), over the trial after
    ``settle`` s (``worlds`` robots each, ball out of the way). Velocities are averaged
    in the frame of the heading each displacement started from."""
    scene, _ = setup()
    grid = np.stack(np.meshgrid(directions, speeds, turns, indexing="ij"), -1).reshape(-1, 3)
    cmd = np.repeat(grid, worlds, axis=0)
    n = len(cmd)
    starts = np.zeros((n, 3))
    starts[:, 2] = rng.uniform(-np.pi, np.pi, n)
    ball = np.tile(OUT_OF_THE_WAY, (n, 1))
    command = _commands(cmd[:, 0], cmd[:, 1], cmd[:, 2])
    frames = int(round(seconds / C.CONTROL_DT))
    poses, _ = drive(_placed(scene, starts, ball), lambda p, b: command, frames)
    first = int(round(settle / C.CONTROL_DT))
    return body_velocity(poses[:, first:]).reshape(len(directions), len(speeds), len(turns),
                                                    worlds, 3).mean(3)


def walk_from_rest(rng: np.random.Generator, worlds: int, seconds: float = 4.0) -> dict:
    """Robots standing at the centre (random heading) start walking straight ahead at
    full command, and others turning in place at full command. Returns {"walk": (W, F)
    m walked along the start heading, "turn": (W, F) rad turned, "yaw": (W, F) unwrapped
    heading of the walkers (rad)}, F the 8 ms frames from the start (0 at frame 0)."""
    scene, _ = setup()
    starts = np.zeros((2 * worlds, 3))
    starts[:, 2] = rng.uniform(-np.pi, np.pi, 2 * worlds)
    walking = np.arange(2 * worlds) < worlds
    command = _commands(np.zeros(2 * worlds), walking * 1.0, ~walking * 1.0)
    poses, _ = drive(_placed(scene, starts, np.tile(OUT_OF_THE_WAY, (2 * worlds, 1))),
                     lambda p, b: command, int(round(seconds / C.CONTROL_DT)))
    yaw = np.unwrap(poses[..., 2], axis=1)
    ahead = np.stack([np.cos(starts[:, 2]), np.sin(starts[:, 2])], -1)
    along = np.einsum("wfk,wk->wf", poses[..., :2] - poses[:, :1, :2], ahead)
    return {"walk": along[walking], "turn": yaw[~walking] - yaw[~walking, :1],
            "yaw": yaw[walking]}


def startup_time(progress: np.ndarray, dt: float = C.CONTROL_DT) -> tuple[float, float]:
    """Fit a first-order start-up to ``progress`` (W, F) (distance or angle from rest,
    sampled every ``dt`` s): x(t) = v (t - tau (1 - exp(-t / tau))), the path of a speed
    rising to v with time constant tau. Returns (tau s, v per s), least squares on the
    mean curve over a grid of tau (5 ms steps up to 1 s)."""
    x = progress.mean(0)
    t = np.arange(len(x)) * dt
    best = (np.inf, 0.0, 0.0)
    for tau in np.arange(0.0, 1.0, 0.005):
        shape = t - tau * (1 - np.exp(-t / tau)) if tau > 0 else t
        v = float(shape @ x / (shape @ shape))
        err = float(np.sum((v * shape - x) ** 2))
        best = min(best, (err, float(tau), v))
    return best[1], best[2]


def heading_diffusion(yaw: np.ndarray, skip: float = 1.0, window: float = 1.0) -> float:
    """rad / sqrt(s): the random walk of a straight walker's heading ``yaw`` (W, F),
    sampled every 8 ms: the standard deviation of its change over ``window`` s
    (non-overlapping windows after ``skip`` s, the mean drift removed), over
    sqrt(window). Windows of a second span several strides, so the sway within a stride
    does not count."""
    n = int(round(window / C.CONTROL_DT))
    y = yaw[:, int(round(skip / C.CONTROL_DT)):]
    k = y.shape[1] // n
    change = y[:, n:k * n:n] - y[:, 0:(k - 1) * n:n] if k > 1 else np.zeros((0, 0))
    change = change - change.mean()
    return float(change.std(ddof=1) / np.sqrt(window))


def approach_gain(rng: np.random.Generator, worlds: int, limits, bins, seconds: float = 8.0,
                  skip: float = 0.5, window: int = 12) -> dict:
    """How the walk responds to the match players' approach (``pursuit``, commands
    renewed every camera frame): over windows of ``window`` 8 ms frames (about the
    abstract engine's tick) after the first ``skip`` s and before the ball is reached,
    the walked speed as a fraction of the walk limits' speed in the commanded direction
    and the yaw rate as a fraction of the commanded |turn| x turn rate (``limits``:
    forward, backward, side m/s, turn rad/s), binned by the commanded |turn| at the
    window's start: edges ``bins`` (K + 1,). Returns {"turn": (K,) bin means of |turn|,
    "speed": (K,) and "yaw": (K,) ratios of means, "samples": (K,) windows}."""
    reached, poses, balls = pursuit(rng, worlds, seconds)
    fwd, back, side, rate = limits
    d, s, t = (np.asarray(a) for a in cal.pursuit_command(poses, balls))
    last = np.where(np.isfinite(reached), reached / C.CONTROL_DT, poses.shape[1]).astype(int)
    rows = []
    for w in range(worlds):
        for f in range(int(round(skip / C.CONTROL_DT)), last[w] - window, window):
            v = body_velocity(poses[w:w + 1, f:f + window + 1])[0]
            c, si = np.cos(d[w, f]), np.sin(d[w, f])
            top = 1.0 / np.hypot(c / (fwd if c >= 0 else back), si / side)
            rows.append((abs(t[w, f]), np.hypot(v[0], v[1]), top * s[w, f],
                         v[2] * np.sign(t[w, f]), abs(t[w, f]) * rate))
    rows = np.asarray(rows)
    which = np.clip(np.digitize(rows[:, 0], bins) - 1, 0, len(bins) - 2)
    out = {"turn": [], "speed": [], "yaw": [], "samples": []}
    for k in range(len(bins) - 1):
        r = rows[which == k]
        out["turn"].append(float(r[:, 0].mean()) if len(r) else float((bins[k] + bins[k + 1]) / 2))
        out["speed"].append(float(r[:, 1].sum() / max(r[:, 2].sum(), 1e-9)) if len(r) else 1.0)
        # Near |turn| 0 the commanded yaw rate is tiny and the ratio noise: kept in [0, 2].
        out["yaw"].append(float(np.clip(r[:, 3].sum() / r[:, 4].sum(), 0.0, 2.0))
                          if len(r) and r[:, 4].sum() > 0 else 1.0)
        out["samples"].append(len(r))
    return out


def body_velocity(poses: np.ndarray) -> np.ndarray:
    """(W, 3) mean robot-frame velocity (vx, vy m/s) and yaw rate (rad/s) of trajectories
    ``poses`` (W, F, 3) sampled every 8 ms."""
    step = np.diff(poses[..., :2], axis=1)
    yaw = poses[:, :-1, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.stack([c * step[..., 0] + s * step[..., 1], -s * step[..., 0] + c * step[..., 1]],
                     -1)
    dyaw = np.angle(np.exp(1j * np.diff(poses[..., 2], axis=1)))
    seconds = (poses.shape[1] - 1) * C.CONTROL_DT
    return np.concatenate([local.sum(1), dyaw.sum(1)[:, None]], -1) / seconds


# -- the same trials in the abstract engine ---------------------------------------------

def abstract_kick_travel(sim: MatchSimulator, kick: int, key: jax.Array, n: int,
                         seconds: float = 10.0) -> np.ndarray:
    """(n,) m the abstract engine's ball travels after kick ``kick`` from the centre
    spot along +x (its kick noise, its ball model; no robot in the way)."""
    bc = sim.cfg.ball
    h = sim.cfg.dt / bc.substeps
    steps = int(round(seconds / h))

    def one(k):
        vel = sim.kick_velocity(jax.random.normal(k, (2,)), jnp.float32(0.0), jnp.int32(kick),
                                bh.KICK_ANGLE[kick])
        xy, _ = jax.lax.fori_loop(0, steps, lambda _, b: balllib.ball_step(
            b[0], b[1], h, sim.field, bc.decel, bc.restitution, bc.post_radius, 1),
            (jnp.zeros(2), vel))
        return jnp.linalg.norm(xy)

    return np.asarray(jax.jit(jax.vmap(one))(jax.random.split(key, n)))


def abstract_time_to_ball(sim: MatchSimulator, rng: np.random.Generator, n: int, key: jax.Array,
                          seconds: float = 8.0) -> np.ndarray:
    """(n,) s for the abstract engine's robots (its walk limits, approach response,
    start-up and motion noise) from
    ``calibration.pursuit_starts`` to come within ``calibration.REACH`` of the ball with
    ``calibration.pursuit_command`` renewed every tick; inf when not within the time."""
    poses, ball = cal.pursuit_starts(rng, n)
    cfg = sim.cfg
    # The other seven robots wait in a row along a side line, out of the way.
    parked = np.stack([np.linspace(-2.5, 2.5, rb.NUM_ROBOTS - 1),
                       np.full(rb.NUM_ROBOTS - 1, 1.9), np.zeros(rb.NUM_ROBOTS - 1)], 1)
    ticks = int(round(seconds / cfg.dt))

    rc = cfg.robot
    moving = jnp.zeros(rb.NUM_ROBOTS, bool).at[0].set(True)

    def one(pose, ball_xy, k):
        def tick(carry, kt):
            p, walked = carry
            d, s, w = cal.pursuit_command(p[0], ball_xy)
            cmd = abstract._idle_command().replace(direction=d, speed=s, turn=w)
            v, omega = rb.body_velocity(cmd, sim.limits, jnp.asarray(False), rc.dribble_factor,
                                        rc.shared_turn_budget, sim.walk_gain)
            target = jnp.zeros((rb.NUM_ROBOTS, 3)).at[0].set(jnp.append(v, omega))
            mean, walked = rb.start_up(walked, target, moving, cfg.dt, rc.startup_walk_s,
                                       rc.startup_turn_s)
            p, _ = rb.move_robots(jax.random.normal(kt, (rb.NUM_ROBOTS, 5)), p, mean[:, :2],
                                  mean[:, 2], moving, cfg.dt, rc, sim.field)
            return (p, walked), jnp.linalg.norm(p[0, :2] - ball_xy) < cal.REACH

        start = jnp.concatenate([pose[None], jnp.asarray(parked, jnp.float32)])
        near0 = jnp.linalg.norm(pose[:2] - ball_xy) < cal.REACH
        _, near = jax.lax.scan(tick, (start, jnp.zeros((rb.NUM_ROBOTS, 3))),
                               jax.random.split(k, ticks))
        near = jnp.concatenate([near0[None], near])
        return jnp.where(near.any(), jnp.argmax(near) * cfg.dt, jnp.inf)

    run = jax.jit(jax.vmap(one))
    return np.asarray(run(jnp.asarray(poses, jnp.float32), jnp.asarray(ball, jnp.float32),
                          jax.random.split(key, n)))
