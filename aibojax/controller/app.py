"""The browser client: the AIBO Controller's panels and the scene editor, served by viser.

viser (a Python-driven web viewer on three.js and React) draws the field in 3D and the
widgets; this module only says what to show. The app is a UDP client of the session
(``aibojax.controller.udp``): everything it shows comes from status packets, everything
it changes goes out as signed commands, as the Impossibles 2007 report's controller
talked to its robots (chapter 9.1).

Panels: the field in 3D (robots as team-coloured boxes, their localization estimates as
translucent ghosts with a heading arrow, the ball; each has a drag gizmo in edit mode);
"Session": play, pause, step, speed, the time slider over the ring buffer, link counters,
and recorded files (``aibojax.controller.recording``: physics match replays), which then
drive every panel instead of the live session until "Live" is pressed;
"Robot": for the selected robot, the camera image with blobs (boxes in the class colour),
lines and the recognised ball overlaid, the colour classes, the x / y / theta
localization densities with the truth marked, and its world model, command, role, LEDs
and links; "Editor": poses, teams, strategies, the ball, and scene files.
"""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import viser

from aibojax.controller import protocol as P
from aibojax.controller.recording import ReplayClock, load_recording
from aibojax.controller.scene import (
    STRATEGIES,
    TEAMS,
    BallSetup,
    RobotSetup,
    SceneSetup,
    load_scene,
    save_scene,
)
from aibojax.controller.udp import ControllerClient
from aibojax.field import DEFAULT_FIELD, beacon_positions, goal_centres, line_segments
from aibojax.vision.render import ROBOT_SIZE, SURFACE_RGB

TEAM_RGB = {"red": (200, 25, 30), "blue": (25, 40, 140)}
CLASS_RGB = np.vstack([SURFACE_RGB[:8], [[0, 0, 0]]]).astype(np.uint8)  # by ColorClass
# The 3D poses follow the telemetry (25 Hz); text is read, not watched: 5 Hz. Every
# update redraws part of the page, which costs tens of ms of CPU without a GPU.
POSE_PERIOD = 0.04  # s
TEXT_PERIOD = 0.2  # s


def _num(v, fmt: str) -> str:
    """``v`` formatted, or "n/a" for a value the source does not have (None)."""
    return "n/a" if v is None else format(v, fmt)


def _rounded(values) -> tuple:
    """Coordinates (m or rad) rounded to a thousandth, as sent to the page."""
    return tuple(round(float(v), 3) for v in values)


def _yaw_wxyz(yaw: float) -> tuple:
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _wxyz_yaw(wxyz) -> float:
    w, x, y, z = wxyz
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def draw_box(img: np.ndarray, box, rgb, scale: int) -> None:
    """Outline an inclusive (u0, v0, u1, v1) pixel box on an image upscaled by ``scale``."""
    h, w = img.shape[:2]
    u0, v0, u1, v1 = (int(c * scale) for c in box)
    u1, v1 = min(u1 + scale - 1, w - 1), min(v1 + scale - 1, h - 1)
    img[v0 : v1 + 1, [u0, u1]] = rgb
    img[[v0, v1], u0 : u1 + 1] = rgb


def draw_segment(img: np.ndarray, a, b, rgb, scale: int) -> None:
    h, w = img.shape[:2]
    n = int(max(abs(b[0] - a[0]), abs(b[1] - a[1])) * scale) + 2
    u = np.clip(np.round(np.linspace(a[0], b[0], n) * scale).astype(int), 0, w - 1)
    v = np.clip(np.round(np.linspace(a[1], b[1], n) * scale).astype(int), 0, h - 1)
    for du in (0, 1):
        img[v, np.clip(u + du, 0, w - 1)] = rgb


def overlay(debug: dict, scale: int = 2) -> tuple[np.ndarray, np.ndarray | None]:
    """(camera image with percepts drawn, colour-class image), both upscaled."""
    cam = iio.imread(debug["image_jpeg"], extension=".jpg")
    cam = np.repeat(np.repeat(cam, scale, 0), scale, 1).copy()
    classes = None
    if debug.get("classes_png"):
        cls = iio.imread(debug["classes_png"], extension=".png")
        classes = CLASS_RGB[np.clip(cls, 0, len(CLASS_RGB) - 1)]
        classes = np.repeat(np.repeat(classes, scale, 0), scale, 1).copy()
    for c, u0, v0, u1, v1, _ in debug.get("blobs", []):
        rgb = (255, 0, 255) if c >= len(CLASS_RGB) else CLASS_RGB[c]
        for img in (cam, classes):
            if img is not None:
                draw_box(img, (u0, v0, u1, v1), rgb, scale)
    for seg in debug.get("lines", []):
        draw_segment(cam, seg[:2], seg[2:], (255, 0, 255), scale)
    ball = debug.get("objects", {}).get("ball")
    if ball and ball[0]:
        cu, cv, r = ball[1], ball[2], ball[3]
        t = np.linspace(0, 2 * math.pi, 64)
        pts = np.stack([cu + r * np.cos(t), cv + r * np.sin(t)], 1)
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            draw_segment(cam, a, b, (0, 255, 255), scale)
    return cam, classes


class ControllerApp:
    """The viser app. ``client`` talks to the session; pages are served on host:port."""

    def __init__(self, client: ControllerClient, host: str = "127.0.0.1", port: int = 8080,
                 scene_dir: str | Path = "scenes"):
        self.client = client
        self.scene_dir = Path(scene_dir)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.server.gui.configure_theme(control_width="large")
        self.selected = 0
        self.robots: dict[int, dict] = {}
        self.fps = 0.0  # panel updates per second
        self.updates = 0  # panel updates so far
        self.replay: ReplayClock | None = None  # a recorded file replaces the live session
        self._stop = threading.Event()
        self._draw_field()
        self._build_gui()
        self._thread = threading.Thread(target=self._loop, daemon=True, name="app")

    # --- scene graph ------------------------------------------------------------------

    def _draw_field(self) -> None:
        f, sc = DEFAULT_FIELD, self.server.scene
        sc.set_up_direction("+z")
        # Software WebGL (headless, no GPU) is slow: no fog, no shadows, and no
        # environment map (image-based lighting per pixel roughly halved the frame rate).
        sc.configure_fog(0.0, 100.0, enabled=False)
        sc.configure_default_lights(enabled=True, cast_shadow=False)
        sc.configure_environment_map(None)
        self.server.initial_camera.position = (0.0, -4.0, 4.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 0.0)
        sc.add_box("/field/carpet", (40, 140, 60), (f.carpet_length, f.carpet_width, 0.01),
                   position=(0, 0, -0.005), cast_shadow=False, receive_shadow=False)
        segs = np.asarray(line_segments(f), np.float64)
        pts = np.concatenate([segs, np.full(segs.shape[:2] + (1,), 0.002)], -1)
        sc.add_line_segments("/field/lines", pts.astype(np.float32), (235, 235, 235),
                             thickness=f.line_width)
        t = np.linspace(0, 2 * math.pi, 33)
        circle = np.stack([f.centre_circle_radius * np.cos(t),
                           f.centre_circle_radius * np.sin(t), np.full_like(t, 0.002)], 1)
        sc.add_line_segments("/field/circle", np.stack([circle[:-1], circle[1:]], 1)
                             .astype(np.float32), (235, 235, 235), thickness=f.line_width)
        for k, (g, rgb) in enumerate(zip(np.asarray(goal_centres(f)),
                                         [(230, 220, 30), (60, 170, 230)], strict=True)):
            sc.add_box(f"/field/goal{k}", rgb, (0.1, f.goal_width, 0.3),
                       position=(g[0] + math.copysign(0.05, g[0]), g[1], 0.15))
        for k, b in enumerate(np.asarray(beacon_positions(f))):
            sc.add_cylinder(f"/field/beacon{k}", radius=0.05, height=0.4, color=(255, 110, 180),
                            position=(b[0], b[1], 0.2))
        self.ball = sc.add_icosphere("/ball", radius=f.ball_radius, color=(255, 120, 0))
        self.ball_gizmo = sc.add_transform_controls(
            "/edit/ball", scale=0.3, disable_rotations=True, active_axes=(True, True, False),
            visible=False)

        @self.ball_gizmo.on_update
        def _(event) -> None:
            if event.phase != "end":
                return
            x, y = self.ball_gizmo.position[:2]
            self.client.send("ball", P.SESSION, x=float(x), y=float(y), vx=0.0, vy=0.0)

    def _robot_nodes(self, i: int, team: str) -> dict:
        sc = self.server.scene
        nodes = {
            "team": team,
            "body": sc.add_box(f"/robot{i}/body", TEAM_RGB[team], ROBOT_SIZE,
                               cast_shadow=False),
            "ghost": sc.add_box(f"/belief{i}/body", TEAM_RGB[team], ROBOT_SIZE, opacity=0.3,
                                cast_shadow=False),
            "arrow": sc.add_arrows(f"/belief{i}/heading", np.zeros((1, 2, 3), np.float32),
                                   (255, 255, 0),
                                   shaft_radius=0.01, head_radius=0.03, head_length=0.06),
            "label": sc.add_label(f"/robot{i}/label", f"robot {i}", position=(0, 0, 0.3)),
            "gizmo": sc.add_transform_controls(
                f"/edit/robot{i}", scale=0.35, active_axes=(True, True, False),
                visible=self.edit.value),
        }

        @nodes["body"].on_click
        def _(_event) -> None:
            self.select(i)

        @nodes["gizmo"].on_update
        def _(event) -> None:
            if event.phase != "end":
                return
            g = nodes["gizmo"]
            self.client.send("teleport", i, x=float(g.position[0]), y=float(g.position[1]),
                             yaw=float(_wxyz_yaw(g.wxyz)))

        return nodes

    # --- widgets ----------------------------------------------------------------------

    def _build_gui(self) -> None:
        gui = self.server.gui
        tabs = gui.add_tab_group()
        with tabs.add_tab("Session"):
            row = gui.add_button_group("run", ("Play", "Pause", "Step"))
            row.on_click(lambda e: self._run_action(e.target.value.lower()))
            self.speed = gui.add_slider("speed", 0.1, 4.0, 0.1, 1.0)
            self.speed.on_update(lambda _: self._set_speed(float(self.speed.value)))
            self.slider = gui.add_slider("time (s)", 0.0, 1.0, 0.04, 1.0)
            self.slider.on_update(self._scrub)
            seek = gui.add_button("Go to time")
            seek.on_click(lambda _: self._seek())
            self.replay_in = gui.add_text("replay file", "")
            replay_row = gui.add_button_group("recording", ("Load replay", "Live"))
            replay_row.on_click(lambda e: self._load_replay() if e.target.value == "Load replay"
                                else self._go_live())
            self.session_md = gui.add_markdown("waiting for the session ...")
        with tabs.add_tab("Robot"):
            self.robot_pick = gui.add_dropdown("robot", ("robot 0",), initial_value="robot 0")
            self.robot_pick.on_update(lambda _: self.select(
                int(self.robot_pick.value.split()[-1])))
            blank = np.zeros((320, 416, 3), np.uint8)
            self.cam_img = gui.add_image(blank, label="camera + percepts")
            self.cls_img = gui.add_image(blank, label="colour classes + blobs")
            self.plots = {}
            for k, unit in (("x", "m"), ("y", "m"), ("theta", "rad")):
                grid = np.linspace(-1, 1, 8)
                self.plots[k] = gui.add_uplot(
                    (grid, np.zeros(8), np.zeros(8)),
                    ({"label": f"{k} ({unit})"}, {"label": "belief", "stroke": "blue"},
                     {"label": "truth", "stroke": "red"}),
                    title=f"localization density over {k} ({unit})", aspect=2.5,
                    scales={"x": {"time": False}})
            self.robot_md = gui.add_markdown("")
        with tabs.add_tab("Editor"):
            self.edit = gui.add_checkbox("drag gizmos", False)
            self.edit.on_update(lambda _: self._show_gizmos())
            self.pose_in = gui.add_vector3("x, y, yaw", (0.0, 0.0, 0.0), step=0.01)
            self.team_in = gui.add_dropdown("team", TEAMS, initial_value=TEAMS[0])
            self.strategy_in = gui.add_dropdown("strategy", STRATEGIES, initial_value=STRATEGIES[0])
            place = gui.add_button("Place robot")
            place.on_click(lambda _: self._place_robot())
            self.ball_in = gui.add_vector2("ball x, y", (0.0, 0.0), step=0.01)
            self.ball_v_in = gui.add_vector2("ball vx, vy", (0.0, 0.0), step=0.05)
            place_ball = gui.add_button("Place ball")
            place_ball.on_click(lambda _: self._place_ball())
            self.file_in = gui.add_text("scene file", str(self.scene_dir / "scene.json"))
            files = gui.add_button_group("file", ("Save", "Load"))
            files.on_click(lambda e: self._save() if e.target.value == "Save" else self._load())
            self.editor_md = gui.add_markdown("")

    def select(self, i: int) -> None:
        self.selected = i
        self.client.subscribe(debug_robot=i)
        tel = self.telemetry(i)
        if tel:
            self.pose_in.value = tuple(round(v, 3) for v in tel["pose"])
            self.team_in.value = tel["team"]
            self.strategy_in.value = tel["strategy"]
        if self.robot_pick.value != f"robot {i}":
            self.robot_pick.value = f"robot {i}"

    def _show_gizmos(self) -> None:
        """Show or hide the drag gizmos; shown, they start on the robots and the ball
        (hidden ones are not moved each frame: fewer messages to the page)."""
        if self.edit.value:
            for i, nodes in self.robots.items():
                if tel := self.telemetry(i):
                    nodes["gizmo"].position = (*tel["pose"][:2], 0.05)
                    nodes["gizmo"].wxyz = _yaw_wxyz(tel["pose"][2])
            if (tel := self.telemetry(0)) and tel["ball"] is not None:
                self.ball_gizmo.position = tuple(tel["ball"])
        self.ball_gizmo.visible = self.edit.value
        for nodes in self.robots.values():
            nodes["gizmo"].visible = self.edit.value

    def _run_action(self, action: str) -> None:
        if self.replay is None:
            self.client.send("session", P.SESSION, action=action, value=1.0)
        elif action == "step":
            self.replay.step()
        else:
            self.replay.playing = action == "play"

    def _set_speed(self, speed: float) -> None:
        if self.replay is None:
            self.client.send("session", P.SESSION, action="speed", value=speed)
        else:
            self.replay.speed = speed

    def _scrub(self, event) -> None:
        """A replay follows the time slider as it is dragged (the live session seeks on
        "Go to time": a seek drops its future)."""
        if self.replay is not None and event.client is not None:
            self.replay.seek(float(self.slider.value))

    def _load_replay(self) -> None:
        try:
            rec = load_recording(self.replay_in.value)
        except (ValueError, OSError) as e:
            self.session_md.content = f"**replay not loaded:** {e}"
            return
        self.replay = ReplayClock(rec)
        # Recordings hold no camera images or densities: the debug panel is cleared.
        self.cam_img.image = np.zeros_like(self.cam_img.image)
        self.cls_img.visible = False
        step = self.slider.step  # slider ends on its grid, the clock clamps to the file
        self.slider.min = round(math.floor(rec.times[0] / step) * step, 2)
        self.slider.max = round(math.ceil(rec.times[-1] / step) * step, 2)

    def _go_live(self) -> None:
        self.replay = None

    def _seek(self) -> None:
        if self.replay is not None:
            self.replay.seek(float(self.slider.value))
            return
        st = self.session()
        if st:
            index = round((self.slider.value - st["history_start"]) / 0.04)
            self.client.send("session", P.SESSION, action="seek",
                             value=float(np.clip(index, 0, st["history"] - 1)))

    def _place_robot(self) -> None:
        i = self.selected
        tel = self.telemetry(i)
        x, y, yaw = self.pose_in.value
        if tel and self.team_in.value != tel["team"]:
            scene = self.current_scene()
            scene.robots[i].team = self.team_in.value
            self._send_scene(scene)  # a team change rebuilds the world
        self.client.send("teleport", i, x=float(x), y=float(y),
                         yaw=float((yaw + math.pi) % (2 * math.pi) - math.pi))
        self.client.send("strategy", i, name=self.strategy_in.value)

    def _place_ball(self) -> None:
        (x, y), (vx, vy) = self.ball_in.value, self.ball_v_in.value
        self.client.send("ball", P.SESSION, x=float(x), y=float(y), vx=float(vx), vy=float(vy))

    def current_scene(self) -> SceneSetup:
        """The scene as the newest telemetry shows it (what Save writes)."""
        robots = []
        for i in range(self.num_robots()):
            t = self.telemetry(i)
            robots.append(RobotSetup(*(float(v) for v in t["pose"]), t["team"], t["strategy"]))
        tel = self.telemetry(0)
        ball = (BallSetup(*tel["ball"][:2], *tel["ball_velocity"])
                if tel and tel["ball"] is not None else BallSetup())
        return SceneSetup(robots, ball)

    def _send_scene(self, scene: SceneSetup) -> None:
        self.client.send("scene", P.SESSION, json=json.dumps(scene.to_doc()))

    def _save(self) -> None:
        try:
            save_scene(self.file_in.value, self.current_scene())
            self.editor_md.content = f"saved `{self.file_in.value}`"
        except (ValueError, OSError) as e:
            self.editor_md.content = f"**not saved:** {e}"

    def _load(self) -> None:
        try:
            scene = load_scene(self.file_in.value)
        except (ValueError, OSError) as e:
            self.editor_md.content = f"**not loaded:** {e}"
            return
        self._send_scene(scene)
        self.editor_md.content = f"loaded `{self.file_in.value}` ({len(scene.robots)} robots)"

    # --- telemetry --------------------------------------------------------------------

    def telemetry(self, i: int) -> dict | None:
        """Robot ``i``'s newest telemetry, or the replay's at its current time."""
        if (r := self.replay) is not None:
            return r.recording.robot_telemetry(r.index, i) if i < r.recording.num_robots \
                else None
        st = self.client.view.latest.get((i, P.TELEMETRY))
        return st.payload if st else None

    def session(self) -> dict | None:
        if (r := self.replay) is not None:
            return r.recording.session_status(r.index, r.playing, r.speed)
        st = self.client.view.latest.get((P.SESSION, P.TELEMETRY))
        return st.payload if st else None

    def sim_time(self) -> float:
        """Simulated seconds of what is shown (the live session's or the replay's)."""
        if (r := self.replay) is not None:
            return float(r.recording.times[r.index])
        return self.client.view.latest[(P.SESSION, P.TELEMETRY)].sim_time

    def num_robots(self) -> int:
        st = self.session()
        return int(st["robots"]) if st else 0

    def start(self) -> ControllerApp:
        self.client.subscribe(debug_robot=self.selected)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self.server.stop()

    def _loop(self) -> None:
        last_sub, last_debug_seq, frames, t0 = time.time(), None, 0, time.time()
        last = next_text = time.perf_counter()
        while not self._stop.is_set():
            now = time.perf_counter()
            if (replay := self.replay) is not None:
                replay.advance(now - last)
            last = now
            try:
                if (st := self.session()) is not None:
                    self._update_scene(st)
                    if now >= next_text:
                        self._update_text(st)
                        next_text = now + TEXT_PERIOD
                dbg = self.client.view.latest.get((self.selected, P.DEBUG))
                if replay is None and dbg is not None and dbg.seq != last_debug_seq:
                    last_debug_seq = dbg.seq
                    self._update_robot_panel(dbg.payload)
            except (KeyError, TypeError, ValueError, IndexError) as e:
                # A well-formed packet with unexpected content must not stop the client.
                self.client.view.counters["bad_content"] += 1
                self.session_md.content = f"bad telemetry content: {e!r}"
            if time.time() - last_sub > 2.0:  # keep the subscription alive
                self.client.subscribe(debug_robot=self.selected)
                last_sub = time.time()
            frames += 1
            self.updates += 1
            if time.time() - t0 > 1.0:
                self.fps, frames, t0 = frames / (time.time() - t0), 0, time.time()
            self._stop.wait(POSE_PERIOD)

    def _update_scene(self, st: dict) -> None:
        """Move the robots, their beliefs and the ball to the newest telemetry. Poses are
        rounded to a millimetre and a milliradian, so that nodes which did not move send
        nothing (viser drops assignments of an unchanged value); all moves of one update
        go to the page as one batch."""
        n = int(st["robots"])
        for i in list(self.robots):
            tel = self.telemetry(i)
            if i >= n or (tel and tel["team"] != self.robots[i]["team"]):
                for node in self.robots.pop(i).values():
                    if hasattr(node, "remove"):
                        node.remove()
        ball = None
        with self.server.atomic():
            for i in range(n):
                tel = self.telemetry(i)
                if tel is None:
                    continue
                if i not in self.robots:
                    self.robots[i] = self._robot_nodes(i, tel["team"])
                nodes = self.robots[i]
                x, y, yaw = _rounded(tel["pose"])
                nodes["body"].position = (x, y, ROBOT_SIZE[2] / 2)
                nodes["body"].wxyz = _yaw_wxyz(yaw)
                nodes["label"].position = (x, y, ROBOT_SIZE[2] + 0.1)
                has_belief = None not in tel["belief"]
                nodes["ghost"].visible = nodes["arrow"].visible = has_belief
                if has_belief:  # hidden nodes are not updated: fewer messages to the page
                    bx, by, byaw = _rounded(tel["belief"])
                    nodes["ghost"].position = (bx, by, ROBOT_SIZE[2] / 2)
                    nodes["ghost"].wxyz = _yaw_wxyz(byaw)
                    nodes["arrow"].points = np.array(
                        [[[bx, by, ROBOT_SIZE[2]], [bx + 0.35 * math.cos(byaw),
                                                    by + 0.35 * math.sin(byaw), ROBOT_SIZE[2]]]],
                        np.float32)
                ball = tel["ball"]
            if ball is not None:
                self.ball.position = _rounded(ball)

    def _update_text(self, st: dict) -> None:
        """The widgets that people read rather than watch (text, the robot list, the time
        slider's range): at ``1 / TEXT_PERIOD`` Hz, each sent only when it changed."""
        n = int(st["robots"])
        names = tuple(f"robot {i}" for i in range(n))
        if self.robot_pick.options != names:
            self.robot_pick.options = names
        hist_end = self.sim_time()
        if self.replay is None:
            self.slider.min = round(st["history_start"], 2)
            self.slider.max = round(max(hist_end, st["history_start"] + 0.04), 2)
        elif self.replay.playing:
            self.slider.value = round(self.replay.time, 2)
        ball = (self.telemetry(0) or {}).get("ball")
        c = self.client.view.counters
        self.session_md.content = (f"**replay** `{st['replay']}` ({st['recording']}), "
                                   f"score {st['score'][0]}:{st['score'][1]}, "
                                   f"half {st['half'] + 1}  \n"
                                   if "replay" in st else "") + (
            f"**{'playing' if st['playing'] else 'paused'}** at {st['speed']:.2f}x, "
            f"sim time {hist_end:.2f} s, {st['frames']} frames, {n} robots  \n"
            f"ball at ({ball[0]:+.3f}, {ball[1]:+.3f}) m  \n" if ball else "") + (
            f"localizer {st['localizer']}, vision tables "
            f"{'loaded' if st['vision'] else 'not loaded (camera image only)'}  \n"
            f"packets: {c['accepted']} accepted, {c.dropped} dropped "
            f"({dict((k, v) for k, v in c.items() if k != 'accepted')})  \n"
            f"panel updates {self.fps:.1f}/s")
        tel = self.telemetry(self.selected)
        if tel:
            self._robot_text(tel)

    def _robot_text(self, t: dict) -> None:
        c = t["command"]
        u = t["uncertainty"]
        leds = "n/a (no team communication between the live robots)" if t["leds"] is None \
            else " ".join("●" if on else "○" for on in t["leds"])
        wm, rel = t.get("world_model"), t["reliability"]
        if wm:
            wm_text = ", ".join(f"{k} ({v[0]:+.2f}, {v[1]:+.2f}) r {v[2]:.2f}"
                                for k, v in wm.items())
        elif rel.get("ball") is not None:  # a match replay keeps the ball's reliability
            wm_text = f"ball reliability {rel['ball']:.2f}"
        else:
            wm_text = "n/a"
        command = "n/a" if c is None else (
            f"direction {c['direction']:+.2f} rad, speed {c['speed']:.2f}, turn "
            f"{c['turn']:+.2f}, head pan {_num(c['head_pan'], '+.2f')}, kick {c['kick']}")
        state = (f"  \nlost: {'yes' if t['lost'] else 'no'}, asks for sensing: "
                 f"{'yes' if t['sensing'] else 'no'}, ball seen: "
                 f"{'yes' if t['ball_seen'] else 'no'}, landmarks seen: "
                 f"{_num(t['landmarks_seen'], 'd')}"
                 if "lost" in t else "")
        self.robot_md.content = (
            f"### robot {self.selected} ({t['team']})\n"
            f"strategy **{t['strategy']}**, role {t['role'] or 'n/a'} (reads {t['reads']})  \n"
            f"true pose ({t['pose'][0]:+.3f}, {t['pose'][1]:+.3f}, {t['pose'][2]:+.2f})  \n"
            f"belief pose {self._belief_text(t['belief'], u)}, reliability "
            f"{_num(rel['pose'], '.2f')}  \n"
            f"ball (true) ({t['ball'][0]:+.3f}, {t['ball'][1]:+.3f})  \n"
            f"world model: {wm_text}{state}  \n"
            f"command: {command}  \n"
            f"skill request: {t['skill_request'] or '-'}  \n"
            f"LEDs: {leds}; links: {t['links'] if t['links'] is not None else 'n/a'}")

    @staticmethod
    def _belief_text(b, u) -> str:
        if None in b:
            return "n/a"
        if min(u) < 0:  # a recording keeps the estimate, not its spread
            return f"({b[0]:+.3f}, {b[1]:+.3f}, {b[2]:+.2f})"
        return (f"({b[0]:+.3f}, {b[1]:+.3f}, {b[2]:+.2f}) ± ({u[0]:.2f}, {u[1]:.2f}, "
                f"{u[2]:.2f})")

    def _update_robot_panel(self, d: dict) -> None:
        cam, classes = overlay(d)
        self.cam_img.image = cam
        self.cls_img.visible = classes is not None
        if classes is not None:
            self.cls_img.image = classes
        tel = self.telemetry(self.selected) or {}
        truth = dict(zip(("x", "y", "theta"), tel.get("pose", (0, 0, 0)), strict=True))
        for k, dens in d.get("densities", {}).items():
            grid = np.linspace(dens["lo"], dens["hi"], len(dens["density"]))
            y = np.asarray(dens["density"], np.float64)
            mark = np.zeros_like(y)
            mark[int(np.argmin(np.abs(grid - truth[k])))] = max(float(y.max()), 1e-6)
            self.plots[k].data = (grid, y, mark)
