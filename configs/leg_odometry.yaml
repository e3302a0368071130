# Leg odometry calibration (eval/calibrate_leg_odometry.py): the five-point path in C
# MuJoCo on the raw leg odometry; seed 1, so that the localize scenario's seed 0 (the
# recorded traces in tests/data) stays out of the fit. Every other default is in
# aibojax/sim/scenarios.py (ScenarioConfig).
name: localize
worlds: 8
physics: mujoco
seed: 1
odometry: legs_raw
