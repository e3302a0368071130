"""Grab, then turn or walk holding the ball, in physics (C MuJoCo, closed loop through the
motion controller), with the ball 13 cm ahead of the shoulders (jittered by 1 cm, robot
yaw by 3 degrees), in worlds the learner never saw (it scored candidates in worlds of
seeds 0-20); Impossibles 2007 report, section 6.1.2.

* Turn: a command to own the ball and turn left plays the grab, then turns about the held
  ball with the grab table's learned hold gait; the body turns 180 degrees within 6.5 s
  and the ball stays within 10 cm of the chin from the end of the grab until the half
  turn in >= 80% of 64 worlds.
* Walk: a command to own the ball and walk ahead at full speed plays the grab, then walks
  with the learned hold walk (about 0.13 m/s); the body covers 1 m within 8.5 s with the
  ball within 10 cm of the chin all the way in >= 80% of 32 worlds (the learner walked
  7 s).
"""

import numpy as np

from aibojax.motion import skills as sk
from aibojax.motion.controller import MotionController
from aibojax.sim.scene import build_scene
from aibojax.sim.skill_eval import hold_turn, hold_walk, place_robot_behind_ball

WORLDS = 64
WALK_WORLDS = 32
WALK_DISTANCE = 1.0  # m
WALK_FRAMES = round(9.0 / 0.008)  # the grab (0.5 s), then 8.5 s walking


def _worlds(scene, count):
    bx, by = sk.BALL_READY[sk.GRAB]
    return place_robot_behind_ball(scene, np.random.default_rng(77), count, bx, by)


def test_turn_180_holding_the_ball():
    scene = build_scene(1)
    ctl = MotionController(sk.SkillBank.load())
    out = hold_turn(scene, ctl, _worlds(scene, WORLDS))
    ok = out.kept(0.10)
    print(f"grab and turn: {ok.mean():.2f} of {WORLDS}; half turn in "
          f"{np.median(out.half_turn) * 0.008:.1f} s (median), chin-ball max "
          f"{np.median(out.chin_max):.3f} m (median)")
    assert ok.mean() >= 0.8, (ok.mean(), out.turned.mean(), out.chin_max.tolist())


def test_walk_ahead_holding_the_ball():
    scene = build_scene(1)
    ctl = MotionController(sk.SkillBank.load())
    assert ctl.bank.hold_walk_params is not None  # the learned hold walk is shipped
    out = hold_walk(scene, ctl, _worlds(scene, WALK_WORLDS), reach=0.10,
                    frames=WALK_FRAMES)
    ok = out.kept(WALK_DISTANCE)
    print(f"grab and walk: {ok.mean():.2f} of {WALK_WORLDS} kept the ball over "
          f"{WALK_DISTANCE} m; walked {np.median(out.distance):.2f} m in {out.seconds:.1f} s "
          f"(median), kept over {np.median(out.kept_distance):.2f} m, chin-ball max "
          f"{np.median(out.chin_max):.3f} m (median)")
    assert ok.mean() >= 0.8, (ok.mean(), out.kept_distance.tolist(), out.chin_max.tolist())
