"""Per-robot agents of the live session: the ``tick(sensors) -> (command, telemetry)`` seam.

Robots with a player strategy run the closed loop of the Impossibles 2007 report
(chapter 2: camera -> vision -> localization -> world model -> decision -> motion) in
``aibojax.controller.loop_agents``; the others run ``ScriptedAgent``, whose strategies
are stand-ins that read the true state (never a belief) and say so in their telemetry:

- ``chase``: walk toward the true ball, turning to face it;
- ``stand``: walk in place;
- ``circle``: walk forward while turning left;
- ``remote``: the last walk command received over the controller link.

``motion_targets`` turns the decided ``aibojax.types.Command`` of every robot into leg
joint targets with the elliptical walk (``aibojax.motion.walk``), one jitted call for
all robots per control frame.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.motion.walk import PARAM_NAMES, WalkCommand, WalkParams, walk_targets
from aibojax.types import Command

ROLE_SCRIPTED = -1


@dataclasses.dataclass(frozen=True)
class Sensors:
    """What a robot's tick gets each control frame. time: s; pose: (3,) true field pose
    (scripted agents only; a closed-loop agent must use ``camera``/``belief``); ball: (3,)
    true ball; belief_pose: (3,) localization estimate; index, team: its identity."""

    time: float
    pose: np.ndarray
    ball: np.ndarray
    belief_pose: np.ndarray
    index: int
    team: str


class Agent(Protocol):
    strategy: str

    def tick(self, sensors: Sensors) -> tuple[Command, dict]: ...


def make_command(direction=0.0, speed=0.0, turn=0.0, head_pan=0.0) -> Command:
    f = np.float32
    return Command(direction=f(direction), speed=f(speed), turn=f(turn), owns_ball=False,
                   head_pan=f(head_pan), kick=np.int32(-1), kick_angle=f(0.0),
                   role=np.int32(ROLE_SCRIPTED), looking=False)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ScriptedAgent:
    """One robot's scripted stand-in (see the module docstring)."""

    def __init__(self, strategy: str = "chase"):
        self.strategy = strategy
        self.remote = make_command()
        self.head_override: float | None = None

    def tick(self, s: Sensors) -> tuple[Command, dict]:
        if self.strategy == "chase":
            dx, dy = s.ball[0] - s.pose[0], s.ball[1] - s.pose[1]
            bearing = _wrap(math.atan2(dy, dx) - s.pose[2])
            dist = math.hypot(dx, dy)
            turn = float(np.clip(bearing, -0.6, 0.6))
            cmd = make_command(direction=float(np.clip(bearing, -1.2, 1.2)),
                               speed=float(np.clip(dist / 0.5, 0.2, 1.0)), turn=turn,
                               head_pan=float(np.clip(bearing, -1.5, 1.5)))
        elif self.strategy == "circle":
            cmd = make_command(speed=0.8, turn=0.3)
        elif self.strategy == "remote":
            cmd = self.remote
        else:
            cmd = make_command()
        if self.head_override is not None:
            cmd = cmd.replace(head_pan=np.float32(self.head_override))
        return cmd, {"role": "scripted", "strategy": self.strategy, "reads": "true state"}


@jax.jit
def _targets(params_vec, direction, speed, turn, t):
    def one(p, d, s, u, tt):
        cmd = WalkCommand(theta=d, speed=s, backward=jnp.float32(0.0), turn=u,
                          irc=jnp.zeros(2))
        return walk_targets(WalkParams.from_vector(p), cmd, tt)[0]

    per_robot = jax.vmap(one, in_axes=(0, 0, 0, 0, None))
    return jax.vmap(per_robot, in_axes=(None, None, None, None, 0))(
        params_vec, direction, speed, turn, t)


def motion_targets(params: np.ndarray, commands: list[Command], times: np.ndarray) -> np.ndarray:
    """(T, R, 12) leg targets for (R, 12) walk parameter vectors and R commands at the
    (T,) times (s): one call covers all control frames until the next decision."""
    d = np.array([c.direction for c in commands], np.float32)
    s = np.array([c.speed for c in commands], np.float32)
    u = np.array([c.turn for c in commands], np.float32)
    return np.asarray(_targets(jnp.asarray(params, jnp.float32), d, s, u,
                               jnp.asarray(times, jnp.float32)))


WALK_PARAM_NAMES = tuple(PARAM_NAMES)
