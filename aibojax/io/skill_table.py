"""Skill tables: the joint keyframes of one blocking skill (a kick, the goalie's block,
a get-up, the grab), one file per skill as in the Impossibles 2007 report, section 6.2.

``<name>.json`` (format ``aibojax.skill``, schema version 1)::

    {"format", "schema_version", "name" (str), "kind" (one of KINDS), "description",
     "interpolation" ("linear" | "cosine" | "step"), "joint_names" [18] (= JOINT_NAMES),
     "times_s" [K] (strictly increasing, first 0), "joints_deg" [K][18] (within the Sony
     limits), "hold_gait" (optional; kind "grab" only), "checksum"}

``hold_gait`` is what the grab plays after its keyframes while it holds the ball: the
ellipse of the walk that turns with the ball (Impossibles 2007 report, section 6.1.2),
``{"params": {name: value} (the walk's ellipse parameters, ``aibojax.motion.walk``),
"irc_m": [x, y] (the rotation centre in the body frame, metres), "walk_params" (optional):
{name: value} (the ellipse of the walk straight ahead with the ball)}``. Without
``walk_params`` a straight dribble walks with the walk's own ellipse.

Keyframe k holds the 18 joint targets at ``times_s[k]``; between keyframes the targets
follow ``interpolation`` (``cosine`` eases in and out, ``step`` holds the earlier one);
the skill ends at ``times_s[-1]``. The ERS-7 model has no mouth actuator, so the mouth
column is carried for the robot and ignored in simulation. ``load_skill_table`` uses NumPy
and the standard library only.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import numpy as np

from aibojax.io.common import TableError, read_json_document, write_json_document
from aibojax.robot import constants as C

FORMAT = "aibojax.skill"
SCHEMA_VERSION = 1
KINDS = ("kick", "block", "getup", "grab")
INTERPOLATIONS = ("linear", "cosine", "step")
JOINT_NAMES = tuple(f"{leg}_{j}" for leg in C.LEGS for j in C.LEG_JOINTS) + (
    *C.HEAD_JOINTS, *C.TAIL_JOINTS, "mouth")
NUM_JOINTS = len(JOINT_NAMES)  # 18
MOUTH_RANGE_DEG = (-55.0, -3.0)  # Sony limit (rUNSWift JointLimit.h)
JOINT_RANGE_DEG = np.concatenate([
    np.rad2deg(C.LEG_JOINT_RANGE).reshape(12, 2), np.rad2deg(C.HEAD_JOINT_RANGE),
    np.rad2deg(C.TAIL_JOINT_RANGE), [MOUTH_RANGE_DEG]])  # (18, 2)
LIMIT_SLACK_DEG = 1e-6
HOLD_FIELDS = {"params", "irc_m", "walk_params"}
FIELDS = ("name", "kind", "description", "interpolation", "joint_names", "times_s",
          "joints_deg")


@dataclasses.dataclass(frozen=True)
class SkillTable:
    """One skill: K keyframes of the 18 joints.

    name            str, the file stem
    kind            one of ``KINDS``
    interpolation   one of ``INTERPOLATIONS``
    times_s         (K,) float64 seconds, strictly increasing, times_s[0] == 0
    joints_deg      (K, 18) float64 degrees, ``JOINT_NAMES`` order
    description     str
    hold_gait       None, or for the grab {"params": {name: float}, "irc_m": (x, y)} and
                    optionally "walk_params": {name: float}
    """

    name: str
    kind: str
    interpolation: str
    times_s: np.ndarray
    joints_deg: np.ndarray
    description: str = ""
    hold_gait: dict | None = None

    @property
    def duration(self) -> float:
        return float(self.times_s[-1])


def validate_skill_table(table: SkillTable, path="<table>") -> SkillTable:
    """Check every field; returns a copy with float64 arrays. Raises ``TableError``."""
    if not isinstance(table.name, str) or not table.name:
        raise TableError(f"{path}: field 'name' must be a non-empty string, got {table.name!r}")
    if table.kind not in KINDS:
        raise TableError(f"{path}: field 'kind' is {table.kind!r}, expected one of {KINDS}")
    if table.interpolation not in INTERPOLATIONS:
        raise TableError(f"{path}: field 'interpolation' is {table.interpolation!r}, "
                         f"expected one of {INTERPOLATIONS}")
    if not isinstance(table.description, str):
        raise TableError(f"{path}: field 'description' must be a string")
    try:
        times = np.asarray(table.times_s, np.float64)
        joints = np.asarray(table.joints_deg, np.float64)
    except (TypeError, ValueError):
        raise TableError(f"{path}: fields 'times_s' and 'joints_deg' must be numeric "
                         "arrays") from None
    if times.ndim != 1 or times.size < 2:
        raise TableError(f"{path}: field 'times_s' must hold >= 2 keyframe times, "
                         f"got shape {times.shape}")
    if not np.isfinite(times).all() or times[0] != 0.0 or not (np.diff(times) > 0).all():
        raise TableError(f"{path}: field 'times_s' must start at 0 and strictly increase, "
                         f"got {times.tolist()}")
    if joints.shape != (times.size, NUM_JOINTS):
        raise TableError(f"{path}: field 'joints_deg' has shape {joints.shape}, expected "
                         f"({times.size}, {NUM_JOINTS})")
    if not np.isfinite(joints).all():
        raise TableError(f"{path}: field 'joints_deg' must be finite")
    lo, hi = JOINT_RANGE_DEG[:, 0] - LIMIT_SLACK_DEG, JOINT_RANGE_DEG[:, 1] + LIMIT_SLACK_DEG
    bad = (joints < lo) | (joints > hi)
    if bad.any():
        k, j = np.argwhere(bad)[0]
        raise TableError(f"{path}: field 'joints_deg' keyframe {k} joint {JOINT_NAMES[j]} is "
                         f"{joints[k, j]:.3f} deg, outside {JOINT_RANGE_DEG[j].tolist()}")
    return dataclasses.replace(table, times_s=times, joints_deg=joints,
                               hold_gait=_valid_hold_gait(table, path))


def _valid_hold_gait(table: SkillTable, path) -> dict | None:
    gait = table.hold_gait
    if gait is None:
        return None
    if table.kind != "grab":
        raise TableError(f"{path}: field 'hold_gait' is only for kind 'grab', not "
                         f"{table.kind!r}")
    if not isinstance(gait, dict) or not {"params", "irc_m"} <= set(gait) <= HOLD_FIELDS:
        raise TableError(f"{path}: field 'hold_gait' must hold 'params' and 'irc_m' and "
                         f"optionally 'walk_params', got {gait!r}")
    irc = gait["irc_m"]
    if not isinstance(irc, list | tuple) or len(irc) != 2 or not all(map(_finite_number, irc)):
        raise TableError(f"{path}: field 'hold_gait.irc_m' must be two finite numbers "
                         f"(x, y metres), got {irc!r}")
    valid = {"params": _valid_params(gait["params"], "params", path),
             "irc_m": [float(v) for v in irc]}
    if "walk_params" in gait:
        valid["walk_params"] = _valid_params(gait["walk_params"], "walk_params", path)
    return valid


def _valid_params(params, field: str, path) -> dict:
    if not isinstance(params, dict) or not params or not all(
            isinstance(k, str) and _finite_number(v) for k, v in params.items()):
        raise TableError(f"{path}: field 'hold_gait.{field}' must map names to finite "
                         f"numbers, got {params!r}")
    return {k: float(v) for k, v in params.items()}


def _finite_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v)


def write_skill_table(path: str | os.PathLike, table: SkillTable) -> dict:
    """Validate and write ``table`` atomically; returns the written document."""
    table = validate_skill_table(table, path)
    doc = {
        "format": FORMAT, "schema_version": SCHEMA_VERSION, "name": table.name,
        "kind": table.kind, "description": table.description,
        "interpolation": table.interpolation, "joint_names": list(JOINT_NAMES),
        "times_s": table.times_s.tolist(),
        "joints_deg": np.round(table.joints_deg, 6).tolist(),
    }
    if table.hold_gait is not None:
        gait = table.hold_gait
        doc["hold_gait"] = {"params": {k: round(v, 6) for k, v in gait["params"].items()},
                            "irc_m": [round(v, 6) for v in gait["irc_m"]]}
        if "walk_params" in gait:
            doc["hold_gait"]["walk_params"] = {k: round(v, 6) for k, v in
                                               gait["walk_params"].items()}
    return write_json_document(path, doc)


def load_skill_table(path: str | os.PathLike) -> SkillTable:
    """Read and validate one skill table. Raises ``TableError`` naming the file and field."""
    doc = read_json_document(path, FORMAT, SCHEMA_VERSION)
    for name in FIELDS:
        if name not in doc:
            raise TableError(f"{path}: field '{name}' is missing")
    if doc["joint_names"] != list(JOINT_NAMES):
        raise TableError(f"{path}: field 'joint_names' must be {list(JOINT_NAMES)}")
    if doc["name"] != Path(path).stem:
        raise TableError(f"{path}: field 'name' is {doc['name']!r} but the file is "
                         f"{Path(path).name}")
    return validate_skill_table(SkillTable(
        name=doc["name"], kind=doc["kind"], interpolation=doc["interpolation"],
        times_s=doc["times_s"], joints_deg=doc["joints_deg"],
        description=doc["description"], hold_gait=doc.get("hold_gait")), path)


def load_skill_tables(directory: str | os.PathLike) -> dict[str, SkillTable]:
    """Every ``*.json`` skill table in ``directory`` by name."""
    return {p.stem: load_skill_table(p) for p in sorted(Path(directory).glob("*.json"))}
