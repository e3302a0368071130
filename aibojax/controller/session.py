"""The live session: one world of 1-8 robots and a ball, stepping in real time on the CPU.

``Session`` owns the C MuJoCo world (``aibojax.controller.world``) and one agent per
robot. A robot with a player strategy (``loop_agents.PLAYER_STRATEGIES``) runs the
closed loop (``aibojax.controller.loop_agents``: its own camera, vision, localization,
world model and decision); the scripted ones (``aibojax.controller.agents``) read the
true state, walk with the elliptical walk, and have one localizer each
(``aibojax.localization.make_localizer``, vmapped over robots) fed with simulated
landmark observations from the true pose and odometry from the true motion
(Impossibles 2007 report, section 9.2.2.4: the simulator's motion & localization
subsystem). While any robot runs the closed loop, the whole world steps by camera
frames of the loop and the scripted robots walk with its motion controller. It can be
paused, stepped frame by frame, run faster or slower than real time, and rewound: a
ring buffer keeps a snapshot every ``SNAPSHOT_FRAMES`` frames of the last ``history_s``
seconds, and ``seek`` restores one (the future is dropped).

Commands arrive from other threads through ``submit`` and are applied at the start of
the next frame, so the world is only touched by the thread that steps it.

The selected robot's debug view (``debug_frame``): its camera image rendered by the
synthetic camera (``aibojax.vision.render``) from its true camera pose (for a
closed-loop robot: the renderer and colour tables of its tick, drawn again, not the very
frame it saw), the vision
pipeline's stages on it (``aibojax.vision.pipeline``: colour classes, blobs, lines,
recognised objects) when colour tables are loaded, and its localization densities.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import queue
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.controller import agents as A
from aibojax.controller import loop_agents as L
from aibojax.controller import protocol as P
from aibojax.controller.scene import STRATEGIES, SceneSetup, default_scene
from aibojax.controller.world import SoccerWorld, build_world
from aibojax.localization import make_localizer, pwl
from aibojax.localization.observation import SensorSim, simulate_percepts
from aibojax.localization.params import LocalizationParams
from aibojax.motion.walk import DEFAULT_VECTOR, LOWER, PARAM_NAMES, UPPER
from aibojax.robot import constants as C
from aibojax.sim.walk_world import leg_max_step
from aibojax.strategy.tsd import ROLE_NAMES

DECIDE_FRAMES = 5  # agents decide every 5 control frames (25 Hz, near the camera's 30)
LOC_FRAMES = 10  # localization update every 10 control frames (12.5 Hz)
SNAPSHOT_FRAMES = 5  # a ring-buffer snapshot every 40 ms
TELEMETRY_FRAMES = 5  # status packets at 25 Hz of simulated time
DENSITY_BINS = 64
HEAD_TILT = -0.35  # rad: neck lowered so the camera sees the carpet ahead


@dataclasses.dataclass
class Snapshot:
    time: float
    state: tuple
    loc_state: object
    telemetry: list[dict]
    loop_state: object = None  # the closed loop's LoopState, if it runs


class Session:
    """See the module docstring. ``tables``: ``aibojax.vision.pipeline.VisionTables`` or
    None (then the camera view shows the rendered image without pipeline overlays)."""

    def __init__(self, scene: SceneSetup | None = None, localizer: str | None = "mcl",
                 localizer_size: int = 256, seed: int = 0, history_s: float = 180.0,
                 tables=None, loop_localization: str = "plpdl"):
        self.scene = scene or default_scene(4)
        self.tables = tables
        self.loop_localization = loop_localization
        self.loop: L.LoopRobots | None = None
        self.key = jax.random.key(seed)
        # localizer None: no localization (estimates NaN), e.g. for quick UI checks.
        self.loc = make_localizer(localizer, localizer_size) if localizer else None
        self.loc_params = LocalizationParams()
        self.sensor_sim = SensorSim()
        self.history: collections.deque[Snapshot] = collections.deque(
            maxlen=int(history_s / (SNAPSHOT_FRAMES * C.CONTROL_DT)))
        self.commands: queue.Queue = queue.Queue()
        self.playing = False
        self.speed = 1.0
        self.steps_pending = 0
        self.frame_count = 0
        self.skills: dict[int, str] = {}
        self.rejected_scenes: list[str] = []
        self.lock = threading.Lock()  # guards world/telemetry reads from other threads
        self._build_loc_fns()
        self.reset(self.scene)

    # --- world ------------------------------------------------------------------------

    def reset(self, scene: SceneSetup) -> None:
        """(Re)build the world from ``scene``; history and localization restart."""
        with self.lock:
            self.scene = scene
            self.world: SoccerWorld = build_world(scene)
            n = self.world.num_robots
            self.agents = [A.ScriptedAgent(r.strategy) for r in scene.robots]
            self.loop = None
            if any(r.strategy in L.PLAYER_STRATEGIES for r in scene.robots):
                self._start_loop()
            self.walk_params = np.tile(np.asarray(DEFAULT_VECTOR, np.float64), (n, 1))
            self.legs = np.tile(self.world.stand_ctrl[:12], (n, 1))
            self.head = np.tile(self.world.stand_ctrl[12:15], (n, 1))
            self.head[:, 0] = HEAD_TILT
            self.commands_now = [A.make_command() for _ in range(n)]
            self.plan_index = DECIDE_FRAMES  # decide at the next frame
            self.agent_telemetry = [{} for _ in range(n)]
            self.key, k = jax.random.split(self.key)
            self.loc_state = self._loc_init(jax.random.split(k, n)) if self.loc else None
            self.last_loc_pose = self.world.robot_poses()
            self.estimates = np.zeros((n, 3))
            self.uncertainty = np.full((n, 3), np.inf)
            self.history.clear()
            self._update_estimates()
            self.telemetry = [self._robot_telemetry(i) for i in range(n)]
            self._snapshot()

    def _start_loop(self) -> None:
        """Run the closed loop from the world's current state (compiles on first use)."""
        if self.tables is None:  # the robots' vision needs colour tables
            from aibojax.vision.default_tables import load_default_tables

            self.tables = load_default_tables()
        self.key, k = jax.random.split(self.key)
        self.loop = L.LoopRobots(self.world.data, self.world.teams,
                                 [a.strategy for a in self.agents], self.tables, k,
                                 self.loop_localization)

    def _build_loc_fns(self) -> None:
        loc, params, sim = self.loc, self.loc_params, self.sensor_sim
        if loc is None:
            return

        def init(keys):
            return jax.vmap(lambda k: loc.init(k, params))(keys)

        def step(states, odometry, poses, pans, key):
            k_m, k_p, k_s = jax.random.split(key, 3)
            n = poses.shape[0]
            states = jax.vmap(loc.motion_update)(states, odometry, jax.random.split(k_m, n))
            obs = jax.vmap(lambda k, p, a: simulate_percepts(k, p, a, loc.features, sim))(
                jax.random.split(k_p, n), poses, pans)
            states = jax.vmap(loc.sensor_update)(states, obs, jax.random.split(k_s, n))
            return states, jax.vmap(loc.estimate)(states)

        def estimate(states):
            return jax.vmap(loc.estimate)(states)

        self._loc_init = jax.jit(init)
        self._loc_step = jax.jit(step)
        self._loc_estimate = jax.jit(estimate)

    def warm_up(self) -> None:
        """Compile the localization step, the debug render and the closed loop now, so
        that the first frames after Play do not stall for the compile (the results are
        dropped)."""
        self.debug_frame(0)
        if self.loop is not None:
            self.loop.warm_up(self.world.data, A.make_command())
            self.loop.estimates()
        if self.loc is not None:
            n = self.world.num_robots
            poses = jnp.asarray(self.world.robot_poses(), jnp.float32)
            jax.block_until_ready(self._loc_step(self.loc_state, jnp.zeros((n, 3), jnp.float32),
                                                 poses, jnp.zeros(n, jnp.float32), self.key))

    # --- commands ---------------------------------------------------------------------

    def submit(self, cmd: P.CommandPacket) -> None:
        """Queue a verified command (any thread); applied at the next frame."""
        self.commands.put(cmd)

    def _apply(self, cmd: P.CommandPacket) -> None:
        p, r = cmd.payload, cmd.robot
        if cmd.kind == "session":
            self._apply_session(p["action"], p["value"])
            return
        if cmd.kind == "scene":
            self._load_scene_json(p["json"])
            return
        if cmd.kind == "ball":
            self.world.set_ball(p["x"], p["y"], p["vx"], p["vy"])
            self._refresh_telemetry()
            return
        if cmd.kind == "teleport":
            if r == P.BALL:
                self.world.set_ball(p["x"], p["y"])
            elif r < self.world.num_robots:
                self.world.set_robot_pose(r, p["x"], p["y"], p["yaw"])
                self.legs[r] = self.world.stand_ctrl[:12]
                self.plan_index = DECIDE_FRAMES
                if self.loop is not None:
                    self.loop.after_teleport()
            self._refresh_telemetry()
            return
        if r >= self.world.num_robots:
            return
        agent = self.agents[r]
        if cmd.kind == "walk":
            agent.strategy = "remote"
            agent.remote = A.make_command(p["direction"], p["speed"], p["turn"])
        elif cmd.kind == "strategy" and p["name"] in STRATEGIES:
            agent.strategy = p["name"]
            if self.loop is not None:
                self.loop.set_strategy(r, p["name"])
            elif p["name"] in L.PLAYER_STRATEGIES:
                self._start_loop()
        elif cmd.kind == "head":
            agent.head_override = p["pan"]
            lo, hi = self.world.model.actuator_ctrlrange[self.world.ctrl_adr[r] + 12]
            self.head[r, 0] = float(np.clip(p["tilt"], lo, hi))
        elif cmd.kind == "param":
            self._apply_param(r, p["name"], p["value"])
        elif cmd.kind == "skill":
            # No skill engine in the scripted loop yet: the request is shown, not run.
            self.skills[r] = p["name"]

    def _apply_session(self, action: str, value: float) -> None:
        if action == "play":
            self.playing = True
        elif action == "pause":
            self.playing = False
        elif action == "step":
            self.playing = False
            self.steps_pending += max(1, int(value))
        elif action == "speed" and 0.05 <= value <= 16:
            self.speed = float(value)
        elif action == "seek":
            self.seek(int(value))

    def _load_scene_json(self, text: str) -> None:
        """Rebuild from a scene document; an invalid one is counted and ignored."""
        import json

        from aibojax.controller.scene import scene_from_doc

        try:
            scene = scene_from_doc(json.loads(text), "scene command")
        except (ValueError, TypeError) as e:
            self.rejected_scenes.append(str(e))
            return
        self.reset(scene)

    def _apply_param(self, robot: int, name: str, value: float) -> None:
        """``walk.<name>`` sets one walk parameter of the robot (clipped to its bounds)."""
        if name.startswith("walk.") and name[5:] in PARAM_NAMES:
            j = PARAM_NAMES.index(name[5:])
            self.walk_params[robot, j] = float(np.clip(value, LOWER[j], UPPER[j]))

    # --- stepping ---------------------------------------------------------------------

    def frame(self) -> int:
        """One 8 ms control frame: agents decide every ``DECIDE_FRAMES`` frames (motion
        targets for those frames in one call), then physics and localization; or, while
        the closed loop runs, one camera frame of it. Returns the control frames run."""
        if self.loop is not None:
            return self._loop_frame()
        w = self.world
        if self.plan_index >= DECIDE_FRAMES:
            self._decide()
        step = leg_max_step()
        target = self.planned_legs[self.plan_index]
        self.plan_index += 1
        self.legs = self.legs + np.clip(target - self.legs, -step, step)
        w.step_frame(self.legs, self.head)
        self._frame_done()
        return 1

    def _frame_done(self) -> None:
        """Count one control frame: the scripted robots' localization every
        ``LOC_FRAMES``, telemetry and a ring-buffer snapshot every ``SNAPSHOT_FRAMES``."""
        self.frame_count += 1
        if self.loc is not None and self.frame_count % LOC_FRAMES == 0:
            self._localize()
        if self.frame_count % SNAPSHOT_FRAMES == 0:
            if self.loop is not None:
                self._update_estimates()
            self._refresh_telemetry()
            self._snapshot()

    def _loop_frame(self) -> int:
        """One camera frame of the closed loop (``loop_agents.LoopRobots.frame``); the
        scripted robots' commands go through its motion controller."""
        scripted = self._scripted_commands()
        self.loop.frame(self.world.data, scripted)
        self.commands_now = self.loop.commands()
        for i in range(self.world.num_robots):
            if self.loop.closed_loop(i):
                role = int(self.commands_now[i].role)
                self.agent_telemetry[i] = {
                    "role": ROLE_NAMES[role] if 0 <= role < len(ROLE_NAMES) else str(role),
                    "reads": "its camera, joints and odometry"}
        for _ in range(L.loop.MOTION_FRAMES):
            self._frame_done()
        return L.loop.MOTION_FRAMES

    def _scripted_commands(self) -> list:
        """Every robot's scripted agent's command now (its telemetry kept)."""
        w = self.world
        poses, ball = w.robot_poses(), w.ball()
        cmds = []
        for i, agent in enumerate(self.agents):
            s = A.Sensors(w.data.time, poses[i], ball[:3], self.estimates[i], i, w.teams[i])
            cmd, tel = agent.tick(s)
            cmds.append(cmd)
            self.agent_telemetry[i] = tel
        return cmds

    def _decide(self) -> None:
        w = self.world
        cmds = self._scripted_commands()
        self.commands_now = cmds
        times = w.data.time + C.CONTROL_DT * np.arange(DECIDE_FRAMES)
        self.planned_legs = A.motion_targets(self.walk_params, cmds, times)
        self.plan_index = 0
        self.head[:, 1] = [c.head_pan for c in cmds]

    def _localize(self) -> None:
        poses = self.world.robot_poses()
        odo = np.zeros_like(poses)
        for i, (a, b) in enumerate(zip(self.last_loc_pose, poses, strict=True)):
            c, s = math.cos(a[2]), math.sin(a[2])
            dx, dy = b[0] - a[0], b[1] - a[1]
            odo[i] = (c * dx + s * dy, -s * dx + c * dy, A._wrap(b[2] - a[2]))
        self.last_loc_pose = poses
        pans = self.head[:, 1]
        self.key, k = jax.random.split(self.key)
        self.loc_state, _ = self._loc_step(self.loc_state, jnp.asarray(odo, jnp.float32),
                                           jnp.asarray(poses, jnp.float32),
                                           jnp.asarray(pans, jnp.float32), k)
        self._update_estimates()

    def _update_estimates(self) -> None:
        """Each robot's pose estimate and spread: the closed loop's own localization, or
        the session's localizer for scripted robots (NaN without one)."""
        n = self.world.num_robots
        if self.loc is None:
            self.estimates, self.uncertainty = np.full((n, 3), np.nan), np.full((n, 3), np.inf)
        else:
            est, unc = self._loc_estimate(self.loc_state)
            self.estimates, self.uncertainty = np.asarray(est, np.float64), np.asarray(unc)
        if self.loop is not None:
            est, unc = self.loop.estimates()
            mine = np.array([self.loop.closed_loop(i) for i in range(n)])
            self.estimates[mine], self.uncertainty[mine] = est[mine], unc[mine]

    def _refresh_telemetry(self) -> None:
        with self.lock:
            self.telemetry = [self._robot_telemetry(i) for i in range(self.world.num_robots)]

    def _snapshot(self) -> None:
        self.history.append(Snapshot(self.world.data.time, self.world.get_state(),
                                     self.loc_state, self.telemetry,
                                     self.loop.state if self.loop else None))

    def seek(self, index: int) -> None:
        """Pause and restore ring-buffer snapshot ``index`` (0 = oldest); later ones go."""
        self.playing = False
        with self.lock:
            snaps = list(self.history)
            if not snaps:
                return
            snap = snaps[int(np.clip(index, 0, len(snaps) - 1))]
            self.world.set_state(snap.state)
            self.loc_state = snap.loc_state
            if self.loop is not None and snap.loop_state is not None:
                self.loop.state = snap.loop_state
            self.history = collections.deque(snaps[: snaps.index(snap) + 1],
                                             maxlen=self.history.maxlen)
            self.legs = np.array([snap.state[3][c : c + 12] for c in self.world.ctrl_adr])
            self.last_loc_pose = self.world.robot_poses()
            self.plan_index = DECIDE_FRAMES
        self._update_estimates()
        self._refresh_telemetry()

    def advance(self, wall_dt: float) -> int:
        """Apply queued commands, then run the frames due after ``wall_dt`` seconds of
        wall time at the current speed (or the pending single steps); returns frames."""
        while True:
            try:
                self._apply(self.commands.get_nowait())
            except queue.Empty:
                break
        n = 0
        if self.playing:
            self._debt = getattr(self, "_debt", 0.0) + wall_dt * self.speed
            n = int(self._debt / C.CONTROL_DT)
            self._debt -= n * C.CONTROL_DT
            n = min(n, 25)  # never more than 0.2 s at once: a slow CPU falls behind instead
        n += self.steps_pending
        self.steps_pending = 0
        done = 0
        while done < n:
            done += self.frame()
        if n and self.frame_count % SNAPSHOT_FRAMES:
            self._refresh_telemetry()
        return done

    # --- telemetry --------------------------------------------------------------------

    def _robot_telemetry(self, i: int) -> dict:
        pose = self.world.robot_poses()[i]
        ball = self.world.ball()
        c = self.commands_now[i]
        tel = self.agent_telemetry[i]
        view = self.loop.robot_view(i) if self.loop is not None else {}
        return {
            "pose": [float(v) for v in pose],
            "height": float(self.world.robot_heights()[i]),
            "belief": [float(v) if np.isfinite(v) else None for v in self.estimates[i]],
            "uncertainty": [float(v) if np.isfinite(v) else -1.0 for v in self.uncertainty[i]],
            "ball": [float(v) for v in ball[:3]],
            "ball_velocity": [float(v) for v in ball[3:5]],
            "ball_belief": view.get("ball_belief"),  # scripted robots have no world model
            "command": {"direction": float(c.direction), "speed": float(c.speed),
                        "turn": float(c.turn), "head_pan": float(c.head_pan),
                        "kick": int(c.kick)},
            "role": tel.get("role", ""),
            "strategy": self.agents[i].strategy,
            "team": self.world.teams[i],
            "skill_request": self.skills.get(i, ""),
            "leds": None,  # no team communication between the live robots
            "links": None,
            "reliability": view.get("reliability", {"pose": _reliability(self.uncertainty[i])}),
            "reads": tel.get("reads", ""),
            "closed_loop": bool(view),
            **{k: view[k] for k in ("world_model", "ball_relative", "lost", "sensing",
                                    "ball_seen", "landmarks_seen") if k in view},
        }

    def session_status(self) -> dict:
        return {"playing": self.playing, "speed": self.speed, "frames": self.frame_count,
                "robots": self.world.num_robots, "history": len(self.history),
                "history_start": self.history[0].time if self.history else 0.0,
                "vision": self.tables is not None,
                "localizer": self.loc.name if self.loc else "off",
                "rejected_scenes": len(self.rejected_scenes)}

    def status_packets(self, seqs: dict, debug: dict | None = None) -> list[bytes]:
        """Encoded status packets of every robot and the session, and the debug payload
        ``debug`` (a ``debug_frame`` result) if given. ``seqs`` maps (robot, channel) to
        the next sequence number and is advanced."""
        with self.lock:
            t = float(self.world.data.time)
            items = [(i, P.TELEMETRY, tel) for i, tel in enumerate(self.telemetry)]
            items.append((P.SESSION, P.TELEMETRY, self.session_status()))
        if debug is not None:
            items.append((debug["robot"], P.DEBUG, debug))
        out = []
        for robot, channel, payload in items:
            seq = seqs.get((robot, channel), 0)
            seqs[(robot, channel)] = seq + 1
            out.append(P.encode_status(robot, channel, seq, t, payload))
        return out

    def densities(self, i: int) -> dict:
        """Localization marginals of robot ``i`` over x, y (m) and theta (rad), each
        ``DENSITY_BINS`` values on [lo, hi]: PLPDL's own piecewise-linear densities, or a
        weighted histogram of MCL's particles (Markov grids are not shown). A closed-loop
        robot's are its own localizer's."""
        if self.loop is not None and self.loop.closed_loop(i):
            loc, st = self.loop.c.world.agent.localizer, self.loop.localizer_state(i)
        elif self.loc is not None:
            loc, st = self.loc, jax.tree.map(lambda a: np.asarray(a[i]), self.loc_state)
        else:
            return {}
        if loc is None:  # the oracle
            return {}
        f = loc.features
        ranges = {"x": (-float(f.carpet[0]), float(f.carpet[0])),
                  "y": (-float(f.carpet[1]), float(f.carpet[1])), "theta": (-math.pi, math.pi)}
        out = {}
        for j, (k, (lo, hi)) in enumerate(ranges.items()):
            if hasattr(st, "theta"):
                grid = np.linspace(lo, hi, DENSITY_BINS)
                dens = np.asarray(pwl.evaluate(getattr(st, k), jnp.asarray(grid)))
            elif hasattr(st, "particles"):
                hist, _ = np.histogram(st.particles[:, j], DENSITY_BINS, (lo, hi),
                                       weights=st.weights)
                dens = hist / ((hi - lo) / DENSITY_BINS)
            else:
                return {}
            out[k] = {"lo": lo, "hi": hi, "density": np.asarray(dens, np.float32).tolist()}
        return out

    def debug_frame(self, i: int) -> dict:
        """The debug payload of robot ``i`` (see ``aibojax.controller.debug_view``)."""
        from aibojax.controller.debug_view import camera_debug

        with self.lock:
            pose = self.world.robot_poses()[i]
            cam = self.world.robot_from_camera(i, pose)
            others = np.delete(self.world.robot_poses(), i, axis=0)
            teams = [t for j, t in enumerate(self.world.teams) if j != i]
            ball = self.world.ball()[:3]
            dens = self.densities(i)
        out = camera_debug(pose, cam, ball, others, teams, self.scene.gain, self.tables,
                           seed=self.frame_count)
        out["densities"] = dens
        out["robot"] = i
        return out


def _reliability(uncertainty: np.ndarray) -> float:
    """Pose reliability in [0, 1] from the localizer's (3,) std: 1 at 0, 0.5 at 0.3 m."""
    if not np.all(np.isfinite(uncertainty)):
        return 0.0
    return float(1.0 / (1.0 + (np.hypot(uncertainty[0], uncertainty[1]) / 0.3) ** 2))


class RealtimeLoop:
    """Step a session in real time in one thread, publish its status to the server's
    subscribers at ``telemetry_hz``, and compute the debug frames they ask for in
    another thread (rendering and vision take longer than a control frame)."""

    def __init__(self, session: Session, server=None, telemetry_hz: float = 25.0,
                 debug_hz: float = 5.0):
        self.session = session
        self.server = server
        self.period = 1.0 / telemetry_hz
        self.debug_period = 1.0 / debug_hz
        self.seqs: dict = {}
        self.debug_ready: dict[int, dict] = {}
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._run, daemon=True, name="session"),
                         threading.Thread(target=self._debug, daemon=True, name="debug")]

    def start(self) -> RealtimeLoop:
        for t in self._threads:
            t.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            if t.is_alive():
                t.join()

    def _run(self) -> None:
        last = time.perf_counter()
        next_pub = last
        while not self._stop.is_set():
            now = time.perf_counter()
            self.session.advance(now - last)
            last = now
            if self.server is not None and now >= next_pub:
                self.server.send_status(self._packets)
                next_pub = now + self.period
            time.sleep(max(0.0, min(C.CONTROL_DT, next_pub - time.perf_counter())))

    def _packets(self, debug_robot: int) -> list[bytes]:
        return self.session.status_packets(self.seqs, self.debug_ready.pop(debug_robot, None))

    def _debug(self) -> None:
        while not self._stop.is_set():
            t0 = time.perf_counter()
            wanted = set(self.server.subscribers.values()) if self.server else set()
            for robot in sorted(r for r in wanted if 0 <= r < self.session.world.num_robots):
                self.debug_ready[robot] = self.session.debug_frame(robot)
            self._stop.wait(max(0.01, self.debug_period - (time.perf_counter() - t0)))
