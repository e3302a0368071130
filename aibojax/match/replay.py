"""Replays of physics matches: one ``.npz`` file per match for the viewer and for video.

The file holds one array per field of ``FIELDS`` (leading axis T, one record every
``REPLAY_EVERY`` camera frames, about 10 Hz) and ``header``: UTF-8 JSON with
``format`` = ``FORMAT``, ``schema_version``, ``num_robots``, ``teams`` (team of each
robot, 0 red / 1 blue), ``period_s`` (s between records), the fields with their shapes
and units, and free ``meta`` (config, seeds). R is the number of robots, robot i of the
scene's robot r{i}. Written atomically; ``load`` checks the header and every field and
names the one that is wrong.
"""

from __future__ import annotations

import os

import numpy as np

from aibojax.io.common import (
    TableError,
    check_header,
    pop_json_header,
    read_npz,
    write_npz_with_header,
)

FORMAT = "aibojax.match_replay"
SCHEMA_VERSION = 2  # 2: field "removed"
REPLAY_EVERY = 3  # camera frames of 32 ms per record: 10.4 Hz

# name: (dtype kind, trailing shape with "R" for robots, unit / meaning)
FIELDS = {
    "time": ("f", (), "s since the first kick-off"),
    "half": ("i", (), "0 first half, 1 second half"),
    "score": ("i", (2,), "goals of team 0, team 1"),
    "pose": ("f", ("R", 3), "true (x m, y m, yaw rad) in the field frame"),
    "joints": ("f", ("R", 17), "hinge joint angles rad, in the scene's joint order"),
    "ball": ("f", (3,), "true ball centre (x, y, z) m"),
    "estimate": ("f", ("R", 3), "robot's own pose estimate (x m, y m, theta rad)"),
    "pose_reliability": ("f", ("R",), "belief's reliability of its own pose, 0..1"),
    "ball_reliability": ("f", ("R",), "belief's reliability of the ball, 0..1"),
    "role": ("i", ("R",), "role index of the player (aibojax.strategy.roles)"),
    "command": ("f", ("R", 3), "walk command (direction rad, speed 0..1, turn rad/s)"),
    "kick": ("i", ("R",), "kick skill commanded (NO_KICK = none)"),
    "leds": ("b", ("R", 3), "face LEDs: link to each teammate slot alive"),
    "removed": ("i", ("R",), "camera frames left of the robot's removal by the referee, "
                "0 in play"),
}


def _shape(spec: tuple, num_robots: int) -> tuple[int, ...]:
    return tuple(num_robots if d == "R" else d for d in spec)


def save(path: str | os.PathLike, records: dict, teams, meta: dict | None = None) -> None:
    """Write one match's ``records`` {field: (T, ...)} (``physics.run_mujoco``'s output
    for one match) with the robots' ``teams`` (R,) atomically to ``path`` (.npz)."""
    teams = [int(t) for t in teams]
    r = len(teams)
    header = {
        "format": FORMAT, "schema_version": SCHEMA_VERSION, "num_robots": r, "teams": teams,
        "period_s": REPLAY_EVERY * 0.032,
        "fields": {k: {"shape": ["T", *_shape(v[1], r)], "unit": v[2]}
                   for k, v in FIELDS.items()},
        "meta": meta or {},
    }
    arrays = {k: np.asarray(records[k]) for k in FIELDS}
    _check(arrays, r, path)
    write_npz_with_header(path, arrays, header)


def load(path: str | os.PathLike) -> tuple[dict, dict]:
    """(header, {field: array (T, ...)}) of a replay; ``TableError`` naming the field
    that is missing or of the wrong shape or dtype."""
    data = read_npz(path, "replay")
    header = pop_json_header(data, path)
    check_header(header, path, FORMAT, SCHEMA_VERSION)
    r = header.get("num_robots")
    if not isinstance(r, int) or not 2 <= r <= 8:
        raise TableError(f"{path}: field 'num_robots' is {r!r}, expected 2..8")
    _check(data, r, path)
    return header, data


def _check(arrays: dict, num_robots: int, path) -> None:
    lengths = set()
    for name, (kind, spec, _) in FIELDS.items():
        if name not in arrays:
            raise TableError(f"{path}: field {name!r} is missing")
        a = arrays[name]
        want = _shape(spec, num_robots)
        if a.ndim != 1 + len(want) or a.shape[1:] != want:
            raise TableError(f"{path}: field {name!r} has shape {a.shape}, expected "
                             f"(T, {', '.join(map(str, want))})")
        if a.dtype.kind != kind:
            raise TableError(f"{path}: field {name!r} has dtype {a.dtype}, expected kind "
                             f"{kind!r}")
        lengths.add(a.shape[0])
    if len(lengths) > 1:
        raise TableError(f"{path}: fields have different record counts {sorted(lengths)}")
