"""Closed-loop robots in the controller's live session: a robot with a player strategy
runs its own camera, vision, localization, world model and decision
(``aibojax.controller.loop_agents``), and its telemetry and densities are its own
stages' outputs. One robot; compiling the loop's tick costs about 100 s of CPU, so the
loop test runs with ``AIBOJAX_SLOW_TESTS=1`` only."""

import math
import os

import numpy as np
import pytest

from aibojax.controller import protocol as P
from aibojax.controller.scene import PLAYER_STRATEGIES, BallSetup, RobotSetup, SceneSetup
from aibojax.controller.session import Session
from aibojax.strategy import player as pl


def _cmd(kind, robot, **payload):
    P.check_payload(kind, payload)
    return P.CommandPacket(kind, robot, 1, 0, payload)


def _step(s: Session, frames: int) -> None:
    s.submit(_cmd("session", P.SESSION, action="step", value=float(frames)))
    s.advance(0.0)


def test_player_strategies_are_the_players():
    for name in PLAYER_STRATEGIES:
        pl.named_strategy(name)  # raises on an unknown name


@pytest.mark.skipif(not os.environ.get("AIBOJAX_SLOW_TESTS"),
                    reason="compiles the closed loop for minutes; AIBOJAX_SLOW_TESTS=1 runs it")
def test_closed_loop_robot_sees_the_ball_decides_and_switches():
    # The robot faces the ball 1 m ahead.
    s = Session(SceneSetup([RobotSetup(-1.0, 0.0, 0.0, "red", "fuzzy_tsd")],
                           BallSetup(0.0, 0.0)), localizer=None)
    assert s.loop is not None and s.loop.closed_loop(0)
    # Warming up compiles by running a frame on a copy: the world and the loop stay put.
    state, t0 = s.loop.state, s.world.data.time
    s.warm_up()
    assert s.loop.state is state and s.world.data.time == t0
    f0 = s.frame_count
    _step(s, 60)
    assert s.frame_count - f0 == 60  # 15 camera frames of the loop, 4 control frames each
    tel = s.telemetry[0]
    assert tel["closed_loop"] and tel["reads"] == "its camera, joints and odometry"
    # Its world model holds the ball where physics has it, in the robot's frame (its
    # field-frame position also needs its pose, which it has not found yet).
    x, y, yaw = tel["pose"]
    dx, dy = tel["ball"][0] - x, tel["ball"][1] - y
    truth = (math.cos(yaw) * dx + math.sin(yaw) * dy, -math.sin(yaw) * dx + math.cos(yaw) * dy)
    # Its bearing is right; its distance was seen short by 0.21-0.27 m (0.32 for 0.53 m,
    # 0.78 for 1.04 m ahead: the loop's ball distances, eval/RESULTS.md, Controller).
    bearing = math.atan2(tel["ball_relative"][1], tel["ball_relative"][0])
    assert abs(bearing - math.atan2(truth[1], truth[0])) < 0.1, (tel, truth)
    assert abs(np.hypot(*tel["ball_relative"]) - np.hypot(*truth)) < 0.35, (tel, truth)
    assert tel["ball_seen"] and tel["reliability"]["ball"] > 0.5, tel
    assert tel["role"] in ("goalie", "defender", "attacker")
    # The command is the tick's own, the estimate and the densities its localizer's.
    cmd = s.loop.commands()[0]
    assert tel["command"]["speed"] == pytest.approx(float(cmd.speed))
    est, _ = s.loop.estimates()
    np.testing.assert_allclose(tel["belief"], est[0], atol=1e-6)
    dens = s.densities(0)
    assert set(dens) == {"x", "y", "theta"}
    grid = np.linspace(dens["x"]["lo"], dens["x"]["hi"], len(dens["x"]["density"]))
    assert np.trapezoid(dens["x"]["density"], grid) == pytest.approx(1.0, abs=0.1)

    # A scripted strategy overrides the loop's commands: "stand" walks in place.
    s.submit(_cmd("strategy", 0, name="stand"))
    _step(s, 8)
    assert not s.telemetry[0]["closed_loop"] and s.telemetry[0]["command"]["speed"] == 0.0
    s.submit(_cmd("strategy", 0, name="all_attack"))
    _step(s, 4)
    assert s.telemetry[0]["closed_loop"]
    # Rewinding restores the loop's state with the world's.
    k = len(s.history) - 3
    snap = list(s.history)[k]
    s.seek(k)
    assert s.loop.state is snap.loop_state and s.world.data.time == pytest.approx(snap.time)
