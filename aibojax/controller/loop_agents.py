"""Closed-loop robots in the live session: every stage real, as the scenarios run them.

A robot whose strategy is one of the player's (``scene.PLAYER_STRATEGIES``: the Impossibles
2007 report's fuzzy team strategy, ``all_attack``, ``all_defence``, ``random``; chapter
8) runs the closed loop of ``aibojax.sim.closed_loop`` in the session's C MuJoCo world:
each camera frame (``closed_loop.MOTION_FRAMES`` x 8 ms = 32 ms) it renders its camera
from the physics state, runs vision, localization on its leg odometry and the landmarks
it saw, its world model and the player's decision (``aibojax.agent``), and the learned
walk's motion controller turns the command into joint targets every 8 ms. Nothing in
its tick sees the true pose. The other robots of the world (scripted strategies) are
stepped by the same motion controller on their scripted commands.

There is no radio between the live robots (every inbox is empty), so the three status
LEDs and link states are not shown; goals are not refereed (no kick-off resets).

``LoopRobots`` holds the loop's state; ``frame`` runs one camera frame on the session's
``mujoco.MjData`` and ``robot_view`` gives robot ``i``'s stage outputs for telemetry.
Compiling the tick for 8 robots takes minutes on a 2-core CPU; it is done once per
(robot count, teams, localization) and kept.
"""

from __future__ import annotations

import copy
import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from aibojax.agent import AgentConfig, make_agent
from aibojax.belief import model as wmlib
from aibojax.controller.scene import PLAYER_STRATEGIES
from aibojax.motion.controller import learned_controller
from aibojax.sim import closed_loop as loop
from aibojax.sim.scene import SCENE_FAST, build_scene
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.types import Command, GameInfo

TEAM_INDEX = {"red": 0, "blue": 1}
# World-model slots shown in the robot panel (aibojax.belief.model's layout).
WM_SLOTS = {"ball": wmlib.BALL, "yellow goal": 1, "sky-blue goal": 2}


@dataclasses.dataclass(frozen=True, eq=False)
class Compiled:
    """The jitted pieces of one (robots, teams, localization) loop; W = 1 world."""

    world: loop.LoopWorld
    physics: loop.MujocoPhysics
    init: object  # (keys (1,), Kinematics (1, ...), strategies (1, R)) -> LoopState (1, ...)
    tick: object  # (LoopState (1, ...), GameInfo (1, R), Command (1, R), mask (1, R)) -> ...
    estimate: object  # LoopState (1, ...) -> (pose (R, 3), spread (R, 3))


_COMPILED: dict[tuple, tuple] = {}


def compiled(teams: tuple[str, ...], localization: str, localization_size: int,
             tables) -> Compiled:
    """The loop of a world with robots of ``teams`` (built once per arguments; the
    tables by identity)."""
    key = (teams, localization, localization_size, id(tables))
    if key not in _COMPILED:
        _COMPILED[key] = (tables, _build(teams, localization, localization_size, tables))
    return _COMPILED[key][1]


def _build(teams: tuple[str, ...], localization: str, localization_size: int,
           tables) -> Compiled:
    player = pl.make_default_player(tsdlib.build_tsd())
    agent = make_agent(player, tables, AgentConfig(localization=localization,
                                                   localization_size=localization_size),
                       loc_params=loop.localization_params())
    world = loop.LoopWorld.create(build_scene(len(teams), SCENE_FAST), agent,
                                  learned_controller())
    world = dataclasses.replace(world, teams=np.array([TEAM_INDEX[t] for t in teams],
                                                      np.int32))

    def tick(state, game, override, mask):
        state, info = loop.robots_tick(world, state, game)
        command = jax.tree.map(lambda o, c: jnp.where(mask, o, c), override, state.command)
        return state.replace(command=command), info

    def estimate(state):
        return jax.vmap(agent.localizer.estimate)(jax.tree.map(lambda x: x[0], state.agents.loc)) \
            if agent.localizer is not None else (state.agents.loc[0], jnp.zeros_like(
                state.agents.loc[0]))

    init = jax.jit(jax.vmap(lambda k, d, s: loop.init_robots(world, k, d, s)))
    return Compiled(world, loop.MujocoPhysics(world), init, jax.jit(jax.vmap(tick)),
                    jax.jit(estimate))


def _robot(tree, i: int):
    """Robot ``i``'s part of a (1, R, ...) pytree, NumPy leaves (PRNG keys dropped)."""
    return jax.tree.map(lambda a: None if jax.dtypes.issubdtype(a.dtype, jax.dtypes.prng_key)
                        else np.asarray(a[0, i]), tree)


def _stack(trees):
    return jax.tree.map(lambda *x: jnp.stack(x), *trees)


class LoopRobots:
    """The closed loop of every robot in one live world (see the module docstring).
    ``teams``, ``strategies``: per robot; ``tables``: the robots' vision tables;
    ``play``: the play of the robot going for the ball (``player.PLAYS``; "kick", as in the
    physics matches, since the walk with the ball under the chin is too slow to dribble)."""

    def __init__(self, data: mujoco.MjData, teams, strategies, tables, key: jax.Array,
                 localization: str = "plpdl", localization_size: int = 32,
                 play: str = "kick"):
        self.teams = list(teams)
        self.strategies = list(strategies)
        self.play = play
        # Before the compile, so a bad play is refused at once.
        params = _stack([self._strategy(s if s in PLAYER_STRATEGIES else "fuzzy_tsd")
                         for s in strategies])
        self.c = compiled(tuple(teams), localization, localization_size, tables)
        self.player_index = np.zeros(len(teams), np.int32)
        for team in set(teams):  # 0 starts as the goalie: the first robot of its team
            members = [i for i, t in enumerate(teams) if t == team]
            self.player_index[members] = np.arange(len(members))
        phys = self._phys(data)
        self.state = self.c.init(key[None], self.c.physics.kinematics(phys),
                                 jax.tree.map(lambda x: x[None], params))

    def _phys(self, data: mujoco.MjData) -> np.ndarray:
        """(1, nstate) the session's physics state in ``MujocoPhysics``' layout."""
        out = np.empty((1, mujoco.mj_stateSize(data.model, self.c.physics.spec)))
        mujoco.mj_getState(data.model, data, out[0], self.c.physics.spec)
        return out

    def _strategy(self, name: str) -> pl.StrategyParams:
        return pl.with_play(pl.named_strategy(name), self.play)

    def closed_loop(self, i: int) -> bool:
        return self.strategies[i] in PLAYER_STRATEGIES

    def set_strategy(self, i: int, name: str) -> None:
        """Robot ``i`` plays ``name`` from its next tick (a player strategy keeps its
        belief; a scripted one overrides its commands)."""
        self.strategies[i] = name
        if name in PLAYER_STRATEGIES:
            new = self._strategy(name)
            agents = self.state.agents
            strategy = jax.tree.map(lambda a, b: a.at[0, i].set(b), agents.strategy, new)
            self.state = self.state.replace(agents=agents.replace(strategy=strategy))

    def game(self) -> GameInfo:
        """(1, R) every robot's GameInfo: no score, red attacks +x."""
        n = len(self.teams)
        team = np.array([TEAM_INDEX[t] for t in self.teams])
        t = jnp.full((1, n), self.state.time[0], jnp.float32)
        return GameInfo(time=t, own_score=jnp.zeros((1, n), jnp.int32),
                        opp_score=jnp.zeros((1, n), jnp.int32),
                        attack_sign=jnp.asarray(np.where(team == 0, 1.0, -1.0)[None],
                                                jnp.float32),
                        player_index=jnp.asarray(self.player_index[None]),
                        seed=jnp.zeros((1, n), jnp.uint32))

    def frame(self, data: mujoco.MjData, scripted: list[Command]) -> None:
        """One camera frame of the world in ``data`` (advanced in place). ``scripted``:
        each robot's scripted command, used where its strategy is not a player's."""
        mask = jnp.asarray([[not self.closed_loop(i) for i in range(len(self.teams))]])
        override = jax.tree.map(lambda *x: jnp.asarray(np.stack(x))[None], *scripted)
        game = self.game()
        phys, self.state, _ = self.c.physics.frame(
            self._phys(data), self.state, lambda s: self.c.tick(s, game, override, mask))
        mujoco.mj_setState(data.model, data, phys[0], self.c.physics.spec)
        mujoco.mj_forward(data.model, data)

    def warm_up(self, data: mujoco.MjData, idle: Command) -> None:
        """Compile the tick and the motion controller by running one frame on a copy of
        ``data``; the loop's state is left as it was. ``idle``: a scripted command."""
        state = self.state
        self.frame(copy.copy(data), [idle] * len(self.teams))
        self.state = state

    def after_teleport(self) -> None:
        """Placed robots stop: their odometry must not read the jump as a walk."""
        self.state = self.state.replace(moved=jnp.zeros_like(self.state.moved),
                                        velocity=jnp.zeros_like(self.state.velocity))

    def estimates(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, 3) each robot's own pose estimate and (R, 3) its spread (m, m, rad)."""
        pose, spread = self.c.estimate(self.state)
        return np.asarray(pose, np.float64), np.asarray(spread, np.float64)

    def localizer_state(self, i: int):
        """Robot ``i``'s localizer state (NumPy leaves), for its densities."""
        return _robot(self.state.agents.loc, i)

    def commands(self) -> list[Command]:
        """Each robot's command of the last tick (NumPy scalars)."""
        cmd = jax.tree.map(lambda a: np.asarray(a[0]), self.state.command)
        return [jax.tree.map(lambda a, i=i: a[i], cmd) for i in range(len(self.teams))]

    def robot_view(self, i: int) -> dict:
        """Robot ``i``'s stage outputs of its last tick: its world model (field-frame
        positions and reliabilities of the ball and the goals; the ball also in its own
        frame, m), whether it is lost or asks for more sensing, and what vision found."""
        if not self.closed_loop(i):
            return {}
        a = _robot(self.state.agents, i)
        wm = a.belief
        rel = np.asarray(wmlib.reliability(wm))
        ball, ball_rel = wm.abs[wmlib.BALL], wm.rel[wmlib.BALL]
        return {
            "ball_belief": [float(ball[0]), float(ball[1])] if rel[wmlib.BALL] > 0 else None,
            "ball_relative": [float(ball_rel[0]), float(ball_rel[1])],
            "reliability": {"pose": float(wm.pose_reliability),
                            **{k: float(rel[s]) for k, s in WM_SLOTS.items()}},
            "world_model": {k: [*(round(float(v), 3) for v in wm.abs[s]),
                                round(float(rel[s]), 2)] for k, s in WM_SLOTS.items()},
            "lost": bool(a.lost), "sensing": bool(a.sensing), "ball_seen": bool(a.ball_seen),
            "landmarks_seen": int(a.landmarks_seen),
        }
