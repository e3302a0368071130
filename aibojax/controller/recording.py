"""Recorded files played in the controller: the same telemetry as the live session.

``load_recording(path)`` reads any of four recorded files and gives, for any time, the
session status and each robot's telemetry dict with the keys of the live session
(``Session._robot_telemetry``), so the browser client shows a recording in the panels
it uses for a live world. What a file does not hold is None (its panel line reads
"n/a"), never made up; no recording holds camera images or localization densities, so
the camera panel stays empty.

Formats (each ``.npz``, read through NumPy without pickles):

- **physics match replay** (``aibojax.match.replay``: ``format`` =
  ``"aibojax.match_replay"``, ``schema_version`` 2): every field of
  ``replay.FIELDS`` (true poses, estimates, reliabilities, roles, commands, kicks,
  LEDs, score), one record about every 0.1 s;
- **abstract match trace** (``save_abstract_trace`` below: ``format`` =
  ``ABSTRACT_FORMAT``, ``schema_version`` ``ABSTRACT_SCHEMA_VERSION`` = 1), the
  abstract match's ``Snapshot`` trace (``aibojax.match.abstract``, ``trace_every``):
  arrays ``time`` (T,) s, ``ball_xy`` (T, 2) m, ``poses`` (T, R, 3) (x m, y m, yaw
  rad), ``score`` (T, 2) goals of team 0, team 1, ``leds`` (T, R, 3) bool, and
  ``header``: UTF-8 JSON bytes with ``format``, ``schema_version``, ``num_robots``,
  ``teams`` (R,) 0 red / 1 blue, ``meta``. The abstract match keeps no estimates,
  roles or commands per snapshot;
- **walk episode** (``aibojax.learn.walk_outputs.write_episode``, written by walk
  training as ``walk_episode.npz``: ``format`` = ``"aibojax.walk_episode"``,
  ``schema_version`` 1): one robot's torso pose and joint angles, 25 records a
  second; the walk world has no ball;
- **scenario trace** (``aibojax.sim.scenarios.save_trace``: ``format`` =
  ``"aibojax.scenario_trace"``, ``schema_version`` 2; files of schema 1 have no
  header and are read too; one robot per world,
  leading axes (W, T) or (T,), one record per 32 ms camera frame: true pose, own
  estimate, ball, lost, sensing, ball seen, holding, goal). It is recognised by its
  ``.pose`` array. Append
  ``#W`` to the path to play world W (default 0).

A ``ReplayClock`` plays a recording: pause, play at a speed, step one record, seek.
"""

from __future__ import annotations

import dataclasses
import os

import jax
import numpy as np

from aibojax.field import DEFAULT_FIELD
from aibojax.io.common import (
    TableError,
    check_header,
    pop_json_header,
    read_npz,
    write_npz_with_header,
)
from aibojax.learn import walk_outputs
from aibojax.match import replay
from aibojax.sim import scenarios
from aibojax.strategy.tsd import ROLE_NAMES

TEAM_NAMES = ("red", "blue")
ABSTRACT_FORMAT = "aibojax.abstract_trace"
ABSTRACT_SCHEMA_VERSION = 1
SCENARIO_FRAME_S = 0.032  # s per record of a scenario trace (one camera frame)
ABSTRACT_FIELDS = {"time": (), "ball_xy": (2,), "poses": ("R", 3), "score": (2,),
                   "leds": ("R", 3)}


@dataclasses.dataclass
class Recording:
    """A loaded recording. ``header``: ``format``, ``num_robots``, ``teams``;
    ``records``: {field: (T, ...)} in the match replay's names
    (``aibojax.match.replay.FIELDS``), only the fields the file holds, plus the
    scenario trace's ``lost``, ``sensing``, ``ball_seen`` (T, R) where it has them."""

    path: str
    header: dict
    records: dict

    @property
    def num_robots(self) -> int:
        return int(self.header["num_robots"])

    @property
    def times(self) -> np.ndarray:
        """(T,) s of each record."""
        return self.records["time"]

    def index(self, t: float) -> int:
        """The last record at or before ``t`` s (the first one before the start)."""
        return int(np.clip(np.searchsorted(self.times, t, "right") - 1, 0, len(self.times) - 1))

    def session_status(self, k: int, playing: bool, speed: float) -> dict:
        """The session status packet's payload at record ``k``."""
        r = self.records
        return {"playing": playing, "speed": speed, "frames": k, "robots": self.num_robots,
                "history": len(self.times), "history_start": float(self.times[0]),
                "vision": False, "localizer": "recorded", "rejected_scenes": 0,
                "replay": self.path, "recording": self.header["format"],
                "score": [int(s) for s in r["score"][k]] if "score" in r else [0, 0],
                "half": int(r["half"][k]) if "half" in r else 0}

    def robot_telemetry(self, k: int, i: int) -> dict:
        """Robot ``i``'s telemetry payload at record ``k`` (keys of the live session)."""
        r = self.records

        def get(name, convert):
            return convert(r[name][k, i]) if name in r else None

        # Velocity from the neighbouring records (the files hold positions only).
        k0, k1 = max(k - 1, 0), min(k + 1, len(self.times) - 1)
        dt = float(self.times[k1] - self.times[k0])
        vel = None
        if "ball" in r:
            vel = (r["ball"][k1, :2] - r["ball"][k0, :2]) / dt if dt > 0 else np.zeros(2)
        command = None
        if "command" in r:
            direction, speed, turn = (float(v) for v in r["command"][k, i])
            command = {"direction": direction, "speed": speed, "turn": turn,
                       "head_pan": None, "kick": get("kick", int)}
        role = get("role", int)
        tel = {
            "pose": [float(v) for v in r["pose"][k, i]],
            "height": None,  # not recorded
            "belief": get("estimate", lambda e: [float(v) for v in e]) or [None] * 3,
            "uncertainty": [-1.0, -1.0, -1.0],
            "ball": None if vel is None else [float(v) for v in r["ball"][k]],
            "ball_velocity": None if vel is None else [float(v) for v in vel],
            "ball_belief": None,
            "command": command,
            "role": None if role is None else
            ROLE_NAMES[role] if 0 <= role < len(ROLE_NAMES) else str(role),
            "strategy": "recorded",
            "team": TEAM_NAMES[int(self.header["teams"][i])],
            "skill_request": "",
            "leds": get("leds", lambda v: [bool(x) for x in v]),
            "links": None,
            "reliability": {"pose": get("pose_reliability", float),
                            "ball": get("ball_reliability", float)},
            "reads": "recorded",
        }
        if "lost" in r:
            tel.update(lost=get("lost", bool), sensing=get("sensing", bool),
                       ball_seen=get("ball_seen", bool), landmarks_seen=None)
        return tel


def save_abstract_trace(path: str | os.PathLike, trace, period_s: float, teams,
                        meta: dict | None = None) -> None:
    """Write one abstract match's ``Snapshot`` trace (``aibojax.match.abstract``, NumPy
    or JAX leaves with leading axis T, one snapshot every ``period_s`` s) with the
    robots' ``teams`` (R,) atomically to ``path`` (.npz; format in the module
    docstring)."""
    teams = [int(t) for t in teams]
    arrays = {"ball_xy": np.asarray(trace.ball_xy, np.float32),
              "poses": np.asarray(trace.poses, np.float32),
              "score": np.asarray(trace.score, np.int32), "leds": np.asarray(trace.leds, bool)}
    arrays["time"] = (np.arange(len(arrays["poses"])) + 1) * np.float32(period_s)
    _check_abstract(arrays, len(teams), path)
    header = {"format": ABSTRACT_FORMAT, "schema_version": ABSTRACT_SCHEMA_VERSION,
              "num_robots": len(teams), "teams": teams, "period_s": period_s,
              "meta": meta or {}}
    write_npz_with_header(path, arrays, header)


def _check_abstract(arrays: dict, num_robots: int, path) -> None:
    lengths = set()
    for name, spec in ABSTRACT_FIELDS.items():
        if name not in arrays:
            raise TableError(f"{path}: field {name!r} is missing")
        want = tuple(num_robots if d == "R" else d for d in spec)
        a = arrays[name]
        if a.shape[1:] != want or a.ndim != 1 + len(want):
            raise TableError(f"{path}: field {name!r} has shape {a.shape}, expected "
                             f"(T, {', '.join(map(str, want))})")
        lengths.add(a.shape[0])
    if len(lengths) > 1:
        raise TableError(f"{path}: fields have different record counts {sorted(lengths)}")


def _abstract(path, data: dict, header: dict) -> Recording:
    check_header(header, path, ABSTRACT_FORMAT, ABSTRACT_SCHEMA_VERSION)
    r = header.get("num_robots")
    if not isinstance(r, int) or not 1 <= r <= 8 or len(header.get("teams", ())) != r:
        raise TableError(f"{path}: field 'num_robots' is {r!r} with teams "
                         f"{header.get('teams')!r}, expected 1..8 and a team per robot")
    _check_abstract(data, r, path)
    ball = np.concatenate([data["ball_xy"], np.full((len(data["time"]), 1),
                                                    DEFAULT_FIELD.ball_radius)], -1)
    records = {"time": data["time"].astype(np.float64), "score": data["score"],
               "pose": data["poses"], "ball": ball, "leds": data["leds"]}
    return Recording(str(path), header, records)


def _scenario(path, world: int) -> Recording:
    trace = scenarios.load_trace(path)  # checks the header and that no field is missing
    pose = trace.pose
    if pose.ndim == 2:  # one world: (T, 3)
        trace = jax.tree.map(lambda v: v[None], trace)
        pose = trace.pose
    if pose.ndim != 3 or pose.shape[-1] != 3:
        raise TableError(f"{path}: field 'pose' has shape {pose.shape}, expected (W, T, 3)")
    if not 0 <= world < len(pose):
        raise TableError(f"{path}: world {world} asked for, the trace has {len(pose)}")
    for name in ("estimate", "ball", "lost", "sensing", "ball_seen", "goal"):
        if getattr(trace, name).shape[:2] != pose.shape[:2]:
            raise TableError(f"{path}: field {name!r} has shape {getattr(trace, name).shape}, "
                             f"expected {pose.shape[:2]} + ...")
    d = jax.tree.map(lambda v: v[world], trace)
    t = len(d.pose)
    records = {"time": np.arange(1, t + 1) * SCENARIO_FRAME_S,
               "score": np.stack([np.cumsum(d.goal == 1), np.cumsum(d.goal == -1)], -1),
               "pose": d.pose[:, None], "estimate": d.estimate[:, None], "ball": d.ball,
               **{k: getattr(d, k)[:, None] for k in ("lost", "sensing", "ball_seen")}}
    header = {"format": scenarios.TRACE_FORMAT, "num_robots": 1, "teams": [0], "world": world}
    return Recording(f"{path}#{world}", header, records)


def _walk(path, data: dict, header: dict) -> Recording:
    check_header(header, path, walk_outputs.EPISODE_FORMAT, walk_outputs.EPISODE_SCHEMA_VERSION)
    for name, want in (("time", ()), ("pose", (3,))):
        a = data.get(name)
        if a is None or a.ndim != 1 + len(want) or a.shape[1:] != want or len(a) == 0:
            raise TableError(f"{path}: field {name!r} has shape "
                             f"{None if a is None else a.shape}, expected (T, {want})")
    if len(data["pose"]) != len(data["time"]):
        raise TableError(f"{path}: field 'pose' has {len(data['pose'])} records, 'time' "
                         f"{len(data['time'])}")
    header = {**header, "num_robots": 1, "teams": [0]}
    records = {"time": data["time"].astype(np.float64), "pose": data["pose"][:, None]}
    return Recording(str(path), header, records)


def load_recording(path) -> Recording:
    """Read a recorded file (module docstring; ``PATH#W`` picks a scenario trace's world
    W). ``TableError`` names the file and the bad field."""
    path, _, world = str(path).partition("#")
    if world and not world.isdigit():
        raise TableError(f"{path}: world '#{world}' must be a number")
    data = read_npz(path)
    if ".pose" in data:
        return _scenario(path, int(world or 0))
    header = pop_json_header(data, path)
    if header.get("format") == ABSTRACT_FORMAT:
        return _abstract(path, data, header)
    if header.get("format") == walk_outputs.EPISODE_FORMAT:
        return _walk(path, data, header)
    header, records = replay.load(path)
    return Recording(str(path), header, records)


class ReplayClock:
    """Where a replay stands: ``time`` s, advanced by ``advance`` while ``playing``."""

    def __init__(self, recording: Recording):
        self.recording = recording
        self.time = float(recording.times[0])
        self.playing = False
        self.speed = 1.0

    @property
    def index(self) -> int:
        return self.recording.index(self.time)

    def advance(self, wall_dt: float) -> None:
        if self.playing:
            self.seek(self.time + wall_dt * self.speed)
            if self.time >= self.recording.times[-1]:
                self.playing = False

    def step(self) -> None:
        """Pause on the next record."""
        self.playing = False
        times = self.recording.times
        self.time = float(times[min(self.index + 1, len(times) - 1)])

    def seek(self, t: float) -> None:
        times = self.recording.times
        self.time = float(np.clip(t, times[0], times[-1]))
