"""The motion controller's state machine, outside physics: commands map to velocities
within the limits, a blocking skill ignores new commands until it ends, a fall starts the
matching get-up, the grab leads to holding, Look turns the body when out of reach."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax.motion import skills as sk
from aibojax.motion.controller import (
    DEFAULT_WALK_LIMITS,
    SKILL,
    STAND,
    WALK,
    MotionController,
    command_velocity,
    fall_skill,
    idle_command,
    learned_controller,
)
from aibojax.robot.kinematics import rotation


@pytest.fixture(scope="module")
def ctl():
    return MotionController(sk.SkillBank.load())


@pytest.fixture(scope="module")
def step(ctl):
    jitted = jax.jit(ctl.step)  # one signature for every call: one compile

    def call(s, c, pose, target=(0.0, 0.0), valid=False):
        return jitted(s, c, pose, jnp.asarray(target, jnp.float32), jnp.bool_(valid))
    return call


UPRIGHT = jnp.eye(4).at[2, 3].set(0.125)


def _pose(axis, angle):
    return UPRIGHT.at[:3, :3].set(rotation(jnp.asarray(axis, jnp.float32), angle))


def test_command_velocity_respects_the_limits():
    lim = jnp.asarray(DEFAULT_WALK_LIMITS)
    cases = [(0.0, 1.0, 0.0, (lim[0], 0, 0)), (np.pi, 1.0, 0.0, (-lim[1], 0, 0)),
             (np.pi / 2, 0.5, 0.0, (0, 0.5 * lim[2], 0)), (0.0, 0.0, -1.0, (0, 0, -lim[3]))]
    for direction, speed, turn, want in cases:
        v = command_velocity(idle_command(direction=direction, speed=speed, turn=turn), lim)
        np.testing.assert_allclose(v, want, atol=1e-6)
    # Diagonal: on the ellipse of the forward and sideways limits.
    v = command_velocity(idle_command(direction=np.pi / 4, speed=1.0), lim)
    assert (v[0] / lim[0]) ** 2 + (v[1] / lim[2]) ** 2 == pytest.approx(1.0, abs=1e-5)


def test_standing_and_walking(ctl, step):
    s = ctl.init()
    s, target, info = step(s, idle_command(), UPRIGHT)
    np.testing.assert_allclose(target, STAND, atol=1e-6)
    walk = idle_command(speed=1.0)
    outs = []
    for _ in range(30):
        s, target, info = step(s, walk, UPRIGHT)
        outs.append(np.asarray(target))
    assert int(s.mode) == WALK and bool(info.accepted)
    assert np.ptp(np.array(outs)[:, :12], axis=0).max() > 0.05  # legs move
    steps = np.abs(np.diff(np.array(outs), axis=0))
    assert (steps <= np.tile([4.865, 5.28, 5.28], 4).max() * 0.008 + 1e-5).all()


def test_skill_blocks_new_commands_until_it_ends(ctl, step):
    """A kick starts, ignores a second kick and a walk, plays its table, then obeys."""
    s = ctl.init()
    kick = idle_command(kick=sk.KICK_FORWARD)
    s, _, info = step(s, kick, UPRIGHT)
    assert int(s.mode) == SKILL and int(s.skill) == sk.KICK_FORWARD
    duration = float(ctl.bank.duration[sk.KICK_FORWARD])
    frames = int(np.ceil(duration / 0.008))
    other = idle_command(kick=sk.KICK_LEFT, speed=1.0, turn=1.0)
    accepted = []
    for _ in range(frames - 1):
        s, target, info = step(s, other, UPRIGHT)
        accepted.append(bool(info.accepted))
        assert int(s.skill) == sk.KICK_FORWARD  # never interrupted
    assert not any(accepted)
    s, _, info = step(s, other, UPRIGHT)
    s, _, info = step(s, other, UPRIGHT)  # the skill is over: the new command runs
    assert bool(info.accepted) and int(s.skill) == sk.KICK_LEFT


def test_skill_targets_follow_the_table(ctl):
    bank = ctl.bank
    t = bank.times[sk.BLOCK]
    mid = 0.5 * (t[0] + t[1])
    got = sk.skill_targets(bank, jnp.int32(sk.BLOCK), jnp.float32(mid))
    want = bank.joints[sk.BLOCK, 0] + 0.5 * (bank.joints[sk.BLOCK, 1] - bank.joints[sk.BLOCK, 0])
    np.testing.assert_allclose(got, want, atol=1e-5)  # linear table
    end = sk.skill_targets(bank, jnp.int32(sk.BLOCK), jnp.float32(bank.duration[sk.BLOCK] + 5))
    np.testing.assert_allclose(end, bank.joints[sk.BLOCK, -1], atol=1e-6)
    mirrored = np.asarray(sk.skill_targets(bank, jnp.int32(sk.BLOCK), jnp.float32(mid), True))
    np.testing.assert_allclose(mirrored[[3, 4, 5, 0, 1, 2]], got[:6], atol=1e-6)  # LF <-> RF
    np.testing.assert_allclose(mirrored[13], -got[13], atol=1e-6)  # pan


@pytest.mark.parametrize("axis, angle, skill, mirrored", [
    ((1, 0, 0), np.pi / 2, sk.GETUP_SIDE, False), ((1, 0, 0), -np.pi / 2, sk.GETUP_SIDE, True),
    ((1, 0, 0), np.pi, sk.GETUP_BACK, False), ((0, 1, 0), np.pi / 2, sk.GETUP_FRONT, False)])
def test_fall_starts_the_matching_getup(ctl, step, axis, angle, skill, mirrored):
    """On the right side (left side up) the side get-up plays as designed, on the left
    side mirrored."""
    pose = _pose(axis, angle)
    fallen, which, mirror = fall_skill(pose[:3, :3])
    assert bool(fallen) and int(which) == skill and bool(mirror) == mirrored
    s = ctl.init()
    s, _, _ = step(s, idle_command(kick=sk.KICK_FORWARD), UPRIGHT)  # busy kicking...
    s, _, info = step(s, idle_command(), pose)  # ...a fall overrides it
    assert int(s.skill) == skill and bool(info.fallen) and bool(s.mirror) == mirrored
    assert not bool(fall_skill(_pose((1, 0, 0), 0.3)[:3, :3])[0])  # a tilt is no fall


def test_grab_then_hold_while_walking(ctl, step):
    s = ctl.init()
    hold = idle_command(owns_ball=True, speed=0.5, turn=0.5)
    s, _, _ = step(s, hold, UPRIGHT)
    assert int(s.skill) == sk.GRAB and int(s.mode) == SKILL
    for _ in range(int(np.ceil(ctl.bank.duration[sk.GRAB] / 0.008)) + 2):
        s, target, info = step(s, hold, UPRIGHT)
    assert bool(s.holding) and int(s.mode) == WALK
    for _ in range(60):  # the head reaches the hold pose while the legs walk
        s, target, info = step(s, hold, UPRIGHT)
    np.testing.assert_allclose(target[12:15], ctl.bank.joints[sk.GRAB, -1, 12:15], atol=1e-5)
    s, _, _ = step(s, idle_command(), UPRIGHT)
    assert not bool(s.holding)


def test_look_turns_the_body_when_out_of_reach(ctl, step):
    s = ctl.init()
    behind_left = jnp.array([-1.0, 0.3])  # behind: the pan cannot reach it
    s, _, info = step(s, idle_command(), UPRIGHT, behind_left, True)
    assert not bool(info.look_reachable) and float(info.velocity[2]) > 0  # turns left
    ahead = jnp.array([0.8, -0.2])
    s, _, info = step(s, idle_command(), UPRIGHT, ahead, True)
    assert bool(info.look_reachable) and float(info.velocity[2]) == 0.0


def test_vmaps_over_robots(ctl):
    batch = 4
    states = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *x.shape)), ctl.init())
    poses = jnp.broadcast_to(UPRIGHT, (batch, 4, 4))
    cmds = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch,)), idle_command(speed=1.0))
    cmds = cmds.replace(kick=jnp.array([-1, 0, 1, 5], jnp.int32))
    step = jax.jit(jax.vmap(functools.partial(ctl.step)))
    s, target, _ = step(states, cmds, poses)
    assert target.shape == (batch, 18)
    np.testing.assert_array_equal(s.mode, [WALK, SKILL, SKILL, SKILL])


def test_walk_phase_carries_over_a_change_of_gait():
    """With the learned walk the cells' periods differ (0.24-0.34 s): the gait phase
    advances by each 8 ms frame's share of that frame's period, so a command moving
    between cells (ahead, sideways, ahead and turning) continues the step where the legs
    are (NumPy sum of dt / period), instead of jumping by walk time x the change of
    1 / period."""
    ctl = learned_controller()
    jitted = jax.jit(ctl.step)
    s = ctl.init()
    cmds = [idle_command(speed=1.0), idle_command(direction=np.pi / 2, speed=1.0),
            idle_command(speed=1.0, turn=0.15)]
    phase, periods = 0.0, set()
    for k in range(150):
        c = cmds[(k // 20) % 3]
        s, _, info = jitted(s, c, UPRIGHT, jnp.zeros(2), jnp.bool_(False))
        period = float(ctl.gait_fn(info.velocity)[0].period)
        periods.add(round(period, 3))
        phase = (phase + 0.008 / period) % 1.0
        assert float(s.walk_phase) == pytest.approx(phase, abs=1e-4), k
    assert max(periods) - min(periods) > 0.02  # the cells' periods differ
