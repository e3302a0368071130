"""The match scene: the 2006 field, the ball and 1-8 ERS-7s in one ``MjModel``.

``build_scene`` starts from the field world of ``aibojax.sim.field_model`` (for the default
field, the committed ``assets/field.xml``) and attaches ``assets/ers7.xml`` once per robot
with ``MjSpec`` attach under the prefix ``r<i>/``. Robots ``0 .. ceil(N/2)-1`` are the red
team, the rest blue (torso and head take the team colour).

Collisions are explicit contact pairs; every geom's ``contype``/``conaffinity`` is 0, so
no all-pairs broadphase runs (MJX evaluates every candidate pair every step, so the pair
list is the cost):

* carpet with each robot's torso, head and four paws (condim 3);
* the ball with the carpet (condim 6: rolling friction), the outer walls, the goal walls,
  the beacon poles and every robot's bumper (a capsule filling the torso box), head and
  paws; all but the carpet bounce it back with ``BALL_RESTITUTION``;
* robot-robot (``robot_contact``): ``"none"``; ``"torso"``, a capsule bumper around each
  torso against the other robots' bumpers; ``"torso_legs"`` (default) adds each bumper
  against the other robots' paws (the paws are the legs' only collision geoms).
  A capsule rather than the torso box, because box-box yields up to 8 contacts a pair
  and capsule-capsule 2. Robots do not collide with walls or goals (the referee keeps
  them on the field).

MJX has no broadphase: every pair is a row of the dense constraint Jacobian whether or not
it touches. ``mjx_pairs`` (the model's ``max_geom_pairs`` numeric, which C MuJoCo ignores)
makes MJX keep, of each group of pairs with the same geom types and condim, the
``mjx_pairs`` nearest by bounding sphere; carpet pairs are never culled. With 8 robots
the default 10 cuts 395 candidate contacts to 135 (the 224 bumper-paw pairs to 10) and
the constraint rows from 1102 to 758: a scrum or a ball touches far fewer than 10 pairs
of one kind at once. Bounding spheres rank long walls wrongly, so the ball meets a torso
through its bumper capsule (not the box, which would share a group with the walls), and
``build_scene`` refuses a ``mjx_pairs`` that would cull a group holding a wall, goal or
pole.

Most of the contacts that remain do not touch either (a standing robot's torso and head
over the carpet, the ball's 14 wall, goal and pole pairs), but each still costs MJX
pyramid rows of the dense constraint Jacobian (nefc x nv, nv = 6 + 23 N) in every solver
iteration. ``mjx_contacts`` (the model's ``max_contact_points`` numeric, also ignored by C
MuJoCo) makes MJX keep, of the contacts of each condim, only the ``mjx_contacts`` most
penetrating; a contact not kept has no force anyway as long as no more than that many
touch at once. The default, ``CONTACTS_PER_ROBOT`` per robot plus ``BALL_CONTACTS``, is
above what was seen touching: at most 5 condim-3 contacts with 1 robot and 32 with 8,
robots standing, pushed around by random joint targets or dropped on their sides and
backs (C MuJoCo, 6 s each, 2026-12-16). With 8 robots it cuts the condim-3 contacts from
114 to 54 and the constraint rows from 758 to 518; with 1 robot from 30 to 12 and from
164 to 92.

Layout of ``qpos``: the ball's free joint first (7), then each robot's 24 (free joint,
12 legs, tilt/pan/nod, tail tilt/pan); ``ctrl``: 17 per robot in ``ers7.xml`` order.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from aibojax.field import DEFAULT_FIELD, Field
from aibojax.sim import physics
from aibojax.sim.field_model import (
    BALL_FRICTION,
    CARPET_FRICTION,
    FIELD_XML,
    field_xml,
)

MAX_ROBOTS = 8
ROBOT_CONTACTS = ("none", "torso", "torso_legs")
TEAM_RGBA = {"red": (0.85, 0.1, 0.1, 1.0), "blue": (0.1, 0.2, 0.85, 1.0)}
PAWS = ("LF_paw", "RF_paw", "LH_paw", "RH_paw")
BODY_GEOMS = ("torso", "head", *PAWS)  # the robot's collision geoms (ers7.xml)
BALL_GEOMS = ("bumper", "head", *PAWS)  # what of a robot the ball meets
# Bumper for robot-robot contact: a capsule along the torso box (0.233 x 0.1 x 0.115 m).
BUMPER_RADIUS = 0.05
BUMPER_HALF_LENGTH = 0.065
BALL_QPOS = slice(0, 7)
BALL_QVEL = slice(0, 6)
ROBOT_NQ, ROBOT_NV, ROBOT_NU = 24, 23, 17
PAW_CARPET_FRICTION = (1.0, 1.0, 0.02, 0.001, 0.001)  # as the ERS-7 model's paws and floor
ROBOT_FRICTION = (0.6, 0.6, 0.005, 0.0001, 0.0001)
# The ball bounces off robots, walls, goals and poles (MuJoCo's default contact, critically
# damped, returned about 0.2 of the normal speed). The league's ball is a hollow plastic
# shell; no measurement of its restitution was found, so we take 0.7 (judgement: hollow
# hard-plastic toy balls bounce 0.6-0.8 off hard plastic; a table-tennis ball, the
# liveliest plastic shell, 0.89 by its rules' drop test of 30.5 cm to 23 cm). The contact
# is a spring-damper (``restitution_solref``): stiffness 5e4 s^-2 (contact lasts about
# 14 ms, 3-4 physics steps; 3 mm of penetration at 0.7 m/s) and constant impedance.
BALL_RESTITUTION = 0.7
BALL_CONTACT_STIFFNESS = 5.0e4  # 1/s^2 (acceleration per metre of penetration)
BALL_CONTACT_IMPEDANCE = 0.95
# The walk's ``fast`` settings with 4 Newton iterations instead of 2: with 2 the ball's
# rolling friction is far from converged (it decelerated at 1.16 m/s^2 instead of the
# 0.57 of the ``accurate`` settings; 4 iterations give 0.57; C MuJoCo, 2026-12-16).
SCENE_FAST = dataclasses.replace(physics.FAST, iterations=4)
# For accelerators: conjugate gradients need no nv x nv factorization (nv = 6 + 23 N), and
# 6 iterations bring the ball's rolling deceleration to the converged 0.57 m/s^2 (4 gave
# 0.49, 2 gave 0.38; C MuJoCo, 1 and 8 robots, 2026-12-16).
SCENE_CG = dataclasses.replace(SCENE_FAST, solver="cg", iterations=6)
SCENE_SETTINGS = {"scene_fast": SCENE_FAST, "scene_cg": SCENE_CG}
# MJX's contacts kept per condim (``max_contact_points``): per robot its four paws and two
# to spare (a fallen robot's torso and head), plus the ball against robots and walls.
CONTACTS_PER_ROBOT = 6
BALL_CONTACTS = 6


def restitution_solref(restitution: float, stiffness: float = BALL_CONTACT_STIFFNESS,
                       impedance: float = BALL_CONTACT_IMPEDANCE) -> tuple[float, float]:
    """MuJoCo's direct ``solref`` (-stiffness, -damping) of a contact that returns
    ``restitution`` (0-1) of the normal speed. With constant impedance d MuJoCo's contact
    acts as the spring-damper x'' = -(k / d) x - b x' (``solref`` = (-k, -b)), whose
    coefficient of restitution is exp(-pi zeta / sqrt(1 - zeta^2)), zeta = b / (2 w),
    w = sqrt(k / d)."""
    if not 0.0 < restitution < 1.0:
        raise ValueError(f"restitution is {restitution}; use a value in (0, 1)")
    log_e = math.log(restitution)
    zeta = -log_e / math.sqrt(math.pi**2 + log_e**2)
    return -stiffness, -2.0 * zeta * math.sqrt(stiffness / impedance)


def team_of(robot: int, num_robots: int) -> str:
    """"red" for the first ceil(N/2) robots, "blue" for the rest."""
    return "red" if robot < math.ceil(num_robots / 2) else "blue"


@dataclasses.dataclass(frozen=True, eq=False)
class Scene:
    """A compiled scene and its index layout (static data, not a pytree).

    ``stand_qpos`` (nq,) and ``stand_ctrl`` (nu,) hold every robot standing at its default
    place (a row on the own half, facing +x) and the ball at the centre spot.
    ``latency_frames``: 8 ms frames between a joint command and the servos acting on it
    (the leg servo model's, ``physics.ServoModel.latency_frames``); whoever steps the
    scene applies it.
    """

    model: mujoco.MjModel
    num_robots: int
    robot_contact: str
    stand_qpos: np.ndarray
    stand_ctrl: np.ndarray
    substeps: int
    latency_frames: int = physics.ERS7_SERVO.latency_frames

    def robot_qpos(self, i: int) -> slice:
        start = 7 + i * ROBOT_NQ
        return slice(start, start + ROBOT_NQ)

    def robot_qvel(self, i: int) -> slice:
        start = 6 + i * ROBOT_NV
        return slice(start, start + ROBOT_NV)

    def robot_ctrl(self, i: int) -> slice:
        return slice(i * ROBOT_NU, (i + 1) * ROBOT_NU)

    def place(self, robot_poses: np.ndarray, ball_xy: np.ndarray) -> np.ndarray:
        """(nq,) standing qpos with robot i at ``robot_poses[i]`` = (x, y, yaw) (m, rad)
        and the ball resting at ``ball_xy`` (2,) m."""
        poses = np.asarray(robot_poses, np.float64).reshape(self.num_robots, 3)
        qpos = self.stand_qpos.copy()
        qpos[0:2] = ball_xy
        for i, (x, y, yaw) in enumerate(poses):
            q = self.robot_qpos(i)
            qpos[q.start : q.start + 2] = x, y
            qpos[q.start + 3 : q.start + 7] = math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)
        return qpos


def _field_spec(field: Field) -> mujoco.MjSpec:
    if field == DEFAULT_FIELD:
        return mujoco.MjSpec.from_file(str(FIELD_XML))
    return mujoco.MjSpec.from_string(field_xml(field))


def _robot_spec(parent: mujoco.MjSpec, rgba: tuple[float, ...]) -> mujoco.MjSpec:
    robot = mujoco.MjSpec.from_file(str(physics.ERS7_XML))
    robot.delete(robot.geom("floor"))
    robot.delete(robot.light("sun"))
    robot.delete(robot.key("stand"))
    # The parent's options win on attach; agree with them so MuJoCo has nothing to warn.
    robot.option.timestep = parent.option.timestep
    robot.memory = parent.memory
    for name in ("torso", "head"):
        robot.geom(name).rgba = rgba
    robot.body("torso").add_geom(
        name="bumper", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[
            -BUMPER_HALF_LENGTH, 0, 0.0045, BUMPER_HALF_LENGTH, 0, 0.0045],
        size=[BUMPER_RADIUS, 0, 0], mass=0, group=3, rgba=[*rgba[:3], 0.3])
    return robot


def _pair(spec, g1: str, g2: str, condim: int, friction, bouncy: bool = False) -> None:
    pair = spec.add_pair(geomname1=g1, geomname2=g2, condim=condim, friction=list(friction))
    if bouncy:
        pair.solref = list(restitution_solref(BALL_RESTITUTION))
        pair.solimp = [BALL_CONTACT_IMPEDANCE, BALL_CONTACT_IMPEDANCE, 0.001, 0.5, 2.0]


def _contact_pairs(spec: mujoco.MjSpec, num_robots: int, robot_contact: str,
                   ball_robot_condim: int) -> None:
    for g in spec.geoms:
        g.contype = 0
        g.conaffinity = 0
    statics = [g.name for g in spec.geoms
               if g.name.startswith(("wall_", "goal_")) or g.name.endswith("_pole")]
    _pair(spec, "ball", "carpet", 6, BALL_FRICTION)
    for s in statics:
        _pair(spec, "ball", s, 3, ROBOT_FRICTION, bouncy=True)
    for i in range(num_robots):
        for g in BODY_GEOMS:
            _pair(spec, f"r{i}/{g}", "carpet", 3, PAW_CARPET_FRICTION if g in PAWS
                  else CARPET_FRICTION)
        for g in BALL_GEOMS:
            _pair(spec, "ball", f"r{i}/{g}", ball_robot_condim, ROBOT_FRICTION, bouncy=True)
    if robot_contact == "none":
        return
    for i in range(num_robots):
        for j in range(num_robots):
            if i < j:
                _pair(spec, f"r{i}/bumper", f"r{j}/bumper", 1, ROBOT_FRICTION)
            if i != j and robot_contact == "torso_legs":
                for p in PAWS:
                    _pair(spec, f"r{i}/bumper", f"r{j}/{p}", 1, ROBOT_FRICTION)


def _check_static_groups(spec: mujoco.MjSpec, mjx_pairs: int) -> None:
    """Raise ``ValueError`` if MJX's culling to ``mjx_pairs`` would touch a group of pairs
    (same geom types and condim) that holds a static geom other than the carpet."""
    types = {g.name: g.type for g in spec.geoms}
    groups: dict[tuple, list[bool]] = {}
    for p in spec.pairs:
        a, b = p.geomname1, p.geomname2
        if "carpet" in (a, b):
            continue
        key = (*sorted((int(types[a]), int(types[b]))), p.condim)
        # the ball and robot geoms ("r<i>/...") move; anything else is a wall, goal or pole
        groups.setdefault(key, []).append(any(g != "ball" and "/" not in g for g in (a, b)))
    for key, static in groups.items():
        if any(static) and len(static) > mjx_pairs:
            raise ValueError(f"mjx_pairs is {mjx_pairs}: it would cull the {len(static)} pairs "
                             f"of geom types/condim {key}, which hold walls, goals or poles")


def default_places(num_robots: int) -> np.ndarray:
    """(N, 3) default (x, y, yaw): red on the -x half facing +x, blue on +x facing -x,
    each team in two files 0.5 m apart."""
    out = []
    for i in range(num_robots):
        red = team_of(i, num_robots) == "red"
        k = i if red else i - math.ceil(num_robots / 2)
        side = -1.0 if red else 1.0
        out.append((side * (0.5 + 0.5 * (k // 2)), 0.5 * (2 * (k % 2) - 1),
                    0.0 if red else math.pi))
    return np.asarray(out)


def build_scene(num_robots: int = 1, settings: str | physics.PhysicsSettings = SCENE_FAST,
                robot_contact: str = "torso_legs", field: Field = DEFAULT_FIELD,
                ball_robot_condim: int = 3, mjx_pairs: int | None = 10,
                mjx_contacts: int | str | None = "auto") -> Scene:
    """Compile the scene with ``num_robots`` ERS-7s (1-8) and the given physics settings.
    ``mjx_pairs`` and ``mjx_contacts`` (None: no limit; "auto": ``CONTACTS_PER_ROBOT`` x
    ``num_robots`` + ``BALL_CONTACTS``) bound MJX's pairs and contacts (module docstring).

    Raises ``ValueError`` naming the argument for a robot count outside 1-8 or an unknown
    ``robot_contact`` (one of ``ROBOT_CONTACTS``).
    """
    if not 1 <= num_robots <= MAX_ROBOTS:
        raise ValueError(f"num_robots is {num_robots}; the scene holds 1 to {MAX_ROBOTS}")
    if robot_contact not in ROBOT_CONTACTS:
        raise ValueError(f"robot_contact {robot_contact!r} unknown; use one of {ROBOT_CONTACTS}")
    if ball_robot_condim not in (1, 3):
        raise ValueError(f"ball_robot_condim is {ball_robot_condim}; use 1 or 3")
    if mjx_pairs is not None and mjx_pairs < 1:
        raise ValueError(f"mjx_pairs is {mjx_pairs}; use None (no culling) or >= 1")
    if mjx_contacts == "auto":
        mjx_contacts = CONTACTS_PER_ROBOT * num_robots + BALL_CONTACTS
    if mjx_contacts is not None and (isinstance(mjx_contacts, str) or mjx_contacts < 1):
        raise ValueError(f"mjx_contacts is {mjx_contacts!r}; use None (no limit), 'auto' or >= 1")
    spec = _field_spec(field)
    spec.modelname = f"aibo_match_{num_robots}"
    places = default_places(num_robots)
    for i in range(num_robots):
        robot = _robot_spec(spec, TEAM_RGBA[team_of(i, num_robots)])
        x, y, yaw = places[i]
        frame = spec.worldbody.add_frame(
            pos=[x, y, 0.0], quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        frame.attach_body(robot.body("torso"), f"r{i}/", "")
    _contact_pairs(spec, num_robots, robot_contact, ball_robot_condim)
    if mjx_pairs is not None:
        _check_static_groups(spec, mjx_pairs)
        spec.add_numeric(name="max_geom_pairs", data=[mjx_pairs])
    if mjx_contacts is not None:
        spec.add_numeric(name="max_contact_points", data=[mjx_contacts])
    model = physics.apply_settings(spec.compile(), settings)
    substeps = int(round(0.008 / model.opt.timestep))
    single = physics.stand_state(physics.load_model(settings))
    stand_ctrl = np.tile(single.ctrl, num_robots)
    scene = Scene(model, num_robots, robot_contact, np.zeros(model.nq), stand_ctrl, substeps)
    qpos = np.zeros(model.nq)
    qpos[:7] = 0.0, 0.0, field.ball_radius, 1.0, 0.0, 0.0, 0.0
    for i in range(num_robots):
        qpos[scene.robot_qpos(i)] = single.qpos
    scene = dataclasses.replace(scene, stand_qpos=qpos)
    return dataclasses.replace(scene, stand_qpos=scene.place(places, (0.0, 0.0)))
