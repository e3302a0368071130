"""The abstract match engine's physical numbers, measured in physics.

``assets/match_calibration.json`` (``FORMAT``, ``SCHEMA_VERSION``, checksummed) holds
what the abstract engine assumes about the robots and the ball, measured through the
motion controller and C MuJoCo with the match scene's calibrated ERS-7 servos by
``eval/calibrate_match.py``:

- ``walk``: forward, backward and sideways speed limits (m/s, walked at full command
  along each axis with the walk table), the turn rate (rad/s, turning in place at full
  command) and ``shared_turn_budget`` (walking while turning at full command is about
  half as fast in both, as ``robots.body_velocity``'s shared budget has it);
  ``startup_s`` {walk, turn}: first-order time constants (s) of the walk's start-up from
  standing, walking straight and turning in place at full command;
  ``heading_noise``: rad / sqrt(s), the random walk of a straight walker's heading;
  ``approach``: the walk's response to the match players' approach (walk toward the
  ball while turning toward it, the command renewed every camera frame): per bin of the
  commanded |turn| fraction ``turn``, the walked ``speed`` as a fraction of the walk
  limits' speed in the commanded direction and the ``yaw`` rate as a fraction of the
  commanded turn (fraction x turn rate); the abstract walk uses it in place of the
  shared budget (``robots.body_velocity``);
- ``ball_decel``: m/s^2, the ball's rolling deceleration on the carpet (from the
  distance balls rolled at known speeds: v0^2 / (2 d));
- ``kicks``: per kick of ``aibojax.motion.skills.KICK_NAMES``, the ball's launch speed
  (m/s) and direction relative to the robot's heading (rad) as mean and standard
  deviation over placed-ball trials, and the distance it travelled (m);
- ``getup_s``: per fall pose, the median time (s) to stand again, or null when no trial
  got up within the trial;
- ``time_to_ball``: the reference trial of ``pursuit_command`` (robots placed at random
  0.5-1.5 m from a ball walk to it): its samples (s), for the agreement test.

``MatchConfig.calibration`` names the table (default: this one); the abstract engine then
takes its walk limits, turn rate, ball deceleration and kicks from it (``apply``).
``load`` checks every field and names the one that is wrong.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from aibojax.io.common import TableError, read_json_document, write_json_document
from aibojax.motion.skills import KICK_NAMES

FORMAT = "aibojax.match_calibration"
# 2: walk.startup_s, walk.heading_noise and walk.approach added (version 1 lacked them).
SCHEMA_VERSION = 2
DEFAULT_CALIBRATION = str(Path(__file__).resolve().parents[2] / "assets"
                          / "match_calibration.json")
FALL_POSES = ("front", "back", "side")
KICK_FIELDS = ("speed_mean", "speed_sd", "angle_mean", "angle_sd", "travel_mean",
               "travel_sd", "trials")
REACH = 0.2  # m, torso-to-ball distance at which a robot has reached the ball


@dataclasses.dataclass(frozen=True)
class Calibration:
    """A loaded table: walk (forward, backward, side m/s, turn rad/s); ball_decel m/s^2;
    kicks {name: {KICK_FIELDS}}; getup_s {pose: s or None}; time_to_ball (N,) s;
    startup (walk, turn) s; heading_noise rad / sqrt(s); walk_gain (turn, speed, yaw)
    tuples of the approach response (``robots.body_velocity``'s ``gain``)."""

    walk: tuple[float, float, float, float]
    shared_turn_budget: bool
    startup: tuple[float, float]
    heading_noise: float
    walk_gain: tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]
    ball_decel: float
    kicks: dict
    getup_s: dict
    time_to_ball: np.ndarray
    source: dict

    def kick_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(speed mean, speed sd, angle mean, angle sd), each (len(KICK_NAMES),) float32
        in the order of ``KICK_NAMES``."""
        cols = [[self.kicks[n][f] for n in KICK_NAMES]
                for f in ("speed_mean", "speed_sd", "angle_mean", "angle_sd")]
        return tuple(np.asarray(c, np.float32) for c in cols)


def resolve(name: str) -> str:
    """``MatchConfig.calibration``'s value as a path ("default": the shipped table)."""
    return DEFAULT_CALIBRATION if name == "default" else name


def _number(doc: dict, key: str, where: str, path, low: float = 0.0,
            high: float = math.inf, allow_none: bool = False):
    if key not in doc:
        raise TableError(f"{path}: field '{where}{key}' is missing")
    v = doc[key]
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not low <= v <= high:
        raise TableError(f"{path}: field '{where}{key}' is {v!r}, expected a number in "
                         f"[{low}, {high}]")
    return float(v)


def _reject_version_1(path) -> None:
    """A clear error for a table of schema version 1 (before the walk's start-up)."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return  # read_json_document reports it
    if isinstance(doc, dict) and doc.get("format") == FORMAT and doc.get("schema_version") == 1:
        raise TableError(
            f"{path}: field 'schema_version' is 1: that table predates the walk's start-up "
            "and approach response (fields 'walk.startup_s', 'walk.heading_noise', "
            f"'walk.approach' of version {SCHEMA_VERSION}); re-measure it with "
            "eval/calibrate_match.py")


def _approach(walk: dict, path) -> tuple:
    a = walk.get("approach")
    if not isinstance(a, dict):
        raise TableError(f"{path}: field 'walk.approach' is missing or not an object")
    cols = []
    for key in ("turn", "speed", "yaw"):
        v = a.get(key)
        if (not isinstance(v, list) or len(v) < 2
                or not all(isinstance(x, int | float) and not isinstance(x, bool)
                           and 0.0 <= x <= 2.0 for x in v)):
            raise TableError(f"{path}: field 'walk.approach.{key}' must be a list of >= 2 "
                             f"numbers in [0, 2], got {v!r}")
        cols.append(tuple(float(x) for x in v))
    if len({len(c) for c in cols}) != 1 or any(np.diff(cols[0]) <= 0):
        raise TableError(f"{path}: field 'walk.approach.turn' must increase and match "
                         "'speed' and 'yaw' in length")
    return tuple(cols)


def load(path: str | Path = DEFAULT_CALIBRATION) -> Calibration:
    """Read and check a calibration table; ``TableError`` naming the wrong field (a
    version 1 table is rejected with what it lacks)."""
    _reject_version_1(path)
    doc = read_json_document(path, FORMAT, SCHEMA_VERSION)
    for key in ("walk", "kicks", "getup_s"):
        if not isinstance(doc.get(key), dict):
            raise TableError(f"{path}: field '{key}' is missing or not an object")
    walk = doc["walk"]
    limits = tuple(_number(walk, k, "walk.", path, 1e-3, 5.0) for k in
                   ("forward_speed", "backward_speed", "side_speed"))
    turn = _number(walk, "turn_rate", "walk.", path, 1e-3, 20.0)
    shared = walk.get("shared_turn_budget")
    if not isinstance(shared, bool):
        raise TableError(f"{path}: field 'walk.shared_turn_budget' is {shared!r}, expected "
                         "true or false")
    startup = walk.get("startup_s")
    if not isinstance(startup, dict):
        raise TableError(f"{path}: field 'walk.startup_s' is missing or not an object")
    startup = tuple(_number(startup, k, "walk.startup_s.", path, 0.0, 5.0)
                    for k in ("walk", "turn"))
    heading = _number(walk, "heading_noise", "walk.", path, 0.0, 5.0)
    gain = _approach(walk, path)
    decel = _number(doc, "ball_decel", "", path, 1e-3, 20.0)
    kicks = {}
    for name in KICK_NAMES:
        k = doc["kicks"].get(name)
        if not isinstance(k, dict):
            raise TableError(f"{path}: field 'kicks.{name}' is missing or not an object")
        kicks[name] = {f: _number(k, f, f"kicks.{name}.", path,
                                  -math.pi if f == "angle_mean" else 0.0,
                                  1e6 if f == "trials" else 20.0) for f in KICK_FIELDS}
    getup = {p: _number(doc["getup_s"], p, "getup_s.", path, 0.0, 60.0, allow_none=True)
             for p in FALL_POSES}
    ttb = doc.get("time_to_ball")
    if (not isinstance(ttb, list) or len(ttb) < 2
            or not all(isinstance(t, int | float) and 0 <= t < 1e3 for t in ttb)):
        raise TableError(f"{path}: field 'time_to_ball' must be a list of >= 2 times in s")
    return Calibration(walk=(*limits, turn), shared_turn_budget=shared, startup=startup,
                       heading_noise=heading, walk_gain=gain, ball_decel=decel,
                       kicks=kicks, getup_s=getup, time_to_ball=np.asarray(ttb, np.float64),
                       source=doc.get("source", {}))


def save(path: str | Path, walk: dict, ball_decel: float, kicks: dict, getup_s: dict,
         time_to_ball, source: dict) -> None:
    """Write a table (checksummed, atomically); ``load`` reads it back."""
    write_json_document(path, {
        "format": FORMAT, "schema_version": SCHEMA_VERSION,
        "description": "Physical numbers of the abstract match engine, measured in physics "
                       "(aibojax.match.calibration).",
        "walk": walk, "ball_decel": ball_decel, "kicks": kicks, "getup_s": getup_s,
        "time_to_ball": [float(t) for t in time_to_ball], "source": source})


def apply(cfg, table: Calibration):
    """A ``MatchConfig`` whose robot speed limits, turn rate, start-up, heading noise
    (per tick of ``cfg.dt``: a random walk of ``heading_noise`` rad / sqrt(s)) and ball
    deceleration are the table's (``walk_table`` cleared: the table already holds its
    speeds). The approach response is not a config field: ``MatchSimulator`` takes
    ``table.walk_gain``."""
    fwd, back, side, turn = table.walk
    robot = dataclasses.replace(cfg.robot, forward_speed=fwd, backward_speed=back,
                                side_speed=side, turn_rate=turn, walk_table=None,
                                shared_turn_budget=table.shared_turn_budget,
                                startup_walk_s=table.startup[0],
                                startup_turn_s=table.startup[1],
                                turn_noise=table.heading_noise / math.sqrt(cfg.dt))
    ball = dataclasses.replace(cfg.ball, decel=table.ball_decel)
    return dataclasses.replace(cfg, robot=robot, ball=ball)


def pursuit_command(pose: np.ndarray, ball_xy: np.ndarray) -> tuple:
    """The reference approach of the time-to-ball trials, for robot ``pose`` (..., 3)
    and ball (..., 2): walk toward the ball at full speed in its direction (robot frame,
    rad) while turning toward it (turn command, -1..1). Returns (direction, speed, turn)
    arrays of shape (...) (jax; NumPy inputs work too)."""
    rel = jnp.asarray(ball_xy) - jnp.asarray(pose)[..., :2]
    b = jnp.arctan2(rel[..., 1], rel[..., 0]) - jnp.asarray(pose)[..., 2]
    bearing = jnp.arctan2(jnp.sin(b), jnp.cos(b))
    return bearing, jnp.ones_like(bearing), jnp.clip(2.0 * bearing, -1.0, 1.0)


def pursuit_starts(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(poses (n, 3), ball (n, 2)) of the time-to-ball trials: the ball at the origin,
    the robot 0.5-1.5 m away at a random bearing, facing a random direction."""
    r = rng.uniform(0.5, 1.5, n)
    a = rng.uniform(-math.pi, math.pi, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a), yaw], 1), np.zeros((n, 2))
