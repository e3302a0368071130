"""Grab and turn in physics (C MuJoCo, closed loop through the motion controller): with
the ball 13 cm ahead of the shoulders (jittered by 1 cm, robot yaw by 3 degrees), a
command to own the ball and turn left plays the grab, then turns about the held ball with
the grab table's learned hold gait (Impossibles 2007 report, section 6.1.2); the body
turns 180 degrees within 6.5 s and the ball stays within 10 cm of the chin from the end
of the grab until the half turn in >= 80% of 64 worlds (worlds the learner never saw:
it scored candidates in worlds of seeds 0-20)."""

import numpy as np

from aibojax.motion import skills as sk
from aibojax.motion.controller import MotionController
from aibojax.sim.scene import build_scene
from aibojax.sim.skill_eval import hold_turn, place_robot_behind_ball

WORLDS = 64


def test_turn_180_holding_the_ball():
    scene = build_scene(1)
    ctl = MotionController(sk.SkillBank.load())
    bx, by = sk.BALL_READY[sk.GRAB]
    qpos = place_robot_behind_ball(scene, np.random.default_rng(77), WORLDS, bx, by)
    out = hold_turn(scene, ctl, qpos)
    ok = out.kept(0.10)
    print(f"grab and turn: {ok.mean():.2f} of {WORLDS}; half turn in "
          f"{np.median(out.half_turn) * 0.008:.1f} s (median), chin-ball max "
          f"{np.median(out.chin_max):.3f} m (median)")
    assert ok.mean() >= 0.8, (ok.mean(), out.turned.mean(), out.chin_max.tolist())
