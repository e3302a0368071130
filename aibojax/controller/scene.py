"""Scene files of the scene editor: robots (pose, team, strategy) and the ball, as JSON.

A scene is what the Impossibles 2007 report's simulator GUI set up before a run
(section 9.2.3): where each of up to eight robots stands, its team and strategy, and
where the ball lies. Files follow the table conventions of ``aibojax.io.common``
(``format``, ``schema_version``, ``checksum``; atomic writes; the loader names the field
that is wrong)::

    {"format": "aibojax-scene", "schema_version": 1,
     "robots": [{"x": -1.0, "y": 0.0, "yaw": 0.0, "team": "red", "strategy": "chase"}, ...],
     "ball": {"x": 0.0, "y": 0.0, "vx": 0.0, "vy": 0.0},
     "lighting": {"gain": 1.0}, "checksum": "..."}

Positions in metres in the field frame of ``aibojax.field``, yaw in radians, ball
velocity in m/s. The field itself is ``aibojax.field.DEFAULT_FIELD``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from aibojax.field import DEFAULT_FIELD, Field
from aibojax.io.common import TableError, read_json_document, write_json_document

FORMAT = "aibojax-scene"
SCHEMA_VERSION = 1
TEAMS = ("red", "blue")
# Scripted stand-ins that read the true state (``aibojax.controller.agents``), and the
# player's strategies, which run the closed loop (``aibojax.controller.loop_agents``).
SCRIPTED_STRATEGIES = ("chase", "stand", "circle", "remote")
PLAYER_STRATEGIES = ("fuzzy_tsd", "all_attack", "all_defence", "random")
STRATEGIES = SCRIPTED_STRATEGIES + PLAYER_STRATEGIES
MAX_ROBOTS = 8


@dataclasses.dataclass
class RobotSetup:
    x: float
    y: float
    yaw: float = 0.0
    team: str = "red"
    strategy: str = "chase"


@dataclasses.dataclass
class BallSetup:
    x: float = 0.0
    y: float = 0.0
    vx: float = 0.0
    vy: float = 0.0


@dataclasses.dataclass
class SceneSetup:
    robots: list[RobotSetup]
    ball: BallSetup = dataclasses.field(default_factory=BallSetup)
    gain: float = 1.0

    def to_doc(self) -> dict:
        return {"format": FORMAT, "schema_version": SCHEMA_VERSION,
                "robots": [dataclasses.asdict(r) for r in self.robots],
                "ball": dataclasses.asdict(self.ball), "lighting": {"gain": self.gain}}

    def poses(self) -> np.ndarray:
        """(R, 3) robot (x, y, yaw)."""
        return np.array([[r.x, r.y, r.yaw] for r in self.robots], np.float64).reshape(-1, 3)


def default_scene(num_robots: int = 4) -> SceneSetup:
    """Robots in two rows facing each other across the centre line, ball on the spot."""
    if not 1 <= num_robots <= MAX_ROBOTS:
        raise ValueError(f"num_robots = {num_robots}: must be in [1, {MAX_ROBOTS}]")
    robots = []
    for i in range(num_robots):
        team = TEAMS[i % 2]
        side = -1.0 if team == "red" else 1.0
        row = i // 2
        robots.append(RobotSetup(x=side * (0.6 + 0.5 * (row % 2)), y=(row - 1.5) * 0.7,
                                 yaw=0.0 if side < 0 else math.pi, team=team))
    return SceneSetup(robots)


def _number(where: str, v, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise TableError(f"{where} = {v!r}: must be a finite number")
    if not lo <= v <= hi:
        raise TableError(f"{where} = {v!r}: must be in [{lo}, {hi}]")
    return float(v)


def scene_from_doc(doc: dict, where: str = "scene", f: Field = DEFAULT_FIELD) -> SceneSetup:
    """Validate a scene document (header already checked); errors name the field."""
    hx, hy = f.carpet_length / 2, f.carpet_width / 2
    robots = doc.get("robots")
    if not isinstance(robots, list) or not 1 <= len(robots) <= MAX_ROBOTS:
        raise TableError(f"{where}: field 'robots' must be a list of 1..{MAX_ROBOTS} robots")
    out = []
    for i, r in enumerate(robots):
        w = f"{where}: field 'robots[{i}]"
        if not isinstance(r, dict) or set(r) != {"x", "y", "yaw", "team", "strategy"}:
            raise TableError(f"{w}' must have exactly x, y, yaw, team, strategy")
        if r["team"] not in TEAMS:
            raise TableError(f"{w}.team' = {r['team']!r}: must be one of {list(TEAMS)}")
        if r["strategy"] not in STRATEGIES:
            raise TableError(f"{w}.strategy' = {r['strategy']!r}: one of {list(STRATEGIES)}")
        out.append(RobotSetup(_number(f"{w}.x'", r["x"], -hx, hx),
                              _number(f"{w}.y'", r["y"], -hy, hy),
                              _number(f"{w}.yaw'", r["yaw"], -math.pi, math.pi),
                              r["team"], r["strategy"]))
    b = doc.get("ball")
    if not isinstance(b, dict) or set(b) != {"x", "y", "vx", "vy"}:
        raise TableError(f"{where}: field 'ball' must have exactly x, y, vx, vy")
    ball = BallSetup(_number(f"{where}: field 'ball.x'", b["x"], -hx, hx),
                     _number(f"{where}: field 'ball.y'", b["y"], -hy, hy),
                     _number(f"{where}: field 'ball.vx'", b["vx"], -10, 10),
                     _number(f"{where}: field 'ball.vy'", b["vy"], -10, 10))
    light = doc.get("lighting")
    if not isinstance(light, dict) or "gain" not in light:
        raise TableError(f"{where}: field 'lighting' must be an object with 'gain'")
    gain = _number(f"{where}: field 'lighting.gain'", light["gain"], 0.1, 4.0)
    return SceneSetup(out, ball, gain)


def save_scene(path, scene: SceneSetup) -> dict:
    """Write ``scene`` atomically with its checksum; returns the document."""
    scene_from_doc(scene.to_doc(), "scene to save")
    return write_json_document(path, scene.to_doc())


def load_scene(path) -> SceneSetup:
    """Read and validate a scene file (``TableError`` names the file and field)."""
    return scene_from_doc(read_json_document(path, FORMAT, SCHEMA_VERSION), str(path))
