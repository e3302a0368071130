"""The match scene: field, ball and 1-8 attached ERS-7s load in C MuJoCo and MJX, contact
classes are as documented, the ball decelerates as stated, and 8 robots + ball stay finite
for 10 s in 64 worlds."""

import math
import os

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx
from mujoco import rollout as mj_rollout

from aibojax.sim.field_model import BALL_DECEL
from aibojax.sim.scene import (
    BALL_RESTITUTION,
    ROBOT_NQ,
    ROBOT_NU,
    SCENE_FAST,
    TEAM_RGBA,
    build_scene,
    restitution_solref,
)


@pytest.fixture(scope="module")
def scene8():
    return build_scene(8)


def _pairs(model):
    names = lambda ids: [model.geom(int(g)).name for g in ids]  # noqa: E731
    return {frozenset(p) for p in zip(names(model.pair_geom1), names(model.pair_geom2),
                                      strict=True)}


def test_layout_prefixes_and_team_colours(scene8):
    m = scene8.model
    assert m.nq == 7 + 8 * ROBOT_NQ and m.nu == 8 * ROBOT_NU
    assert m.joint(1).name == "r0/root" and m.actuator(ROBOT_NU).name == "r1/LF_j1"
    np.testing.assert_allclose(m.geom("r0/torso").rgba, TEAM_RGBA["red"])
    np.testing.assert_allclose(m.geom("r7/torso").rgba, TEAM_RGBA["blue"])
    q = scene8.robot_qpos(3)
    assert m.jnt_qposadr[m.joint("r3/root").id] == q.start
    assert m.actuator_trnid[scene8.robot_ctrl(2).start, 0] == m.joint("r2/LF_j1").id


def test_contact_classes_are_explicit_pairs(scene8):
    m = scene8.model
    assert not m.geom_contype.any() and not m.geom_conaffinity.any()
    pairs = _pairs(m)
    for g in ("torso", "head", "LF_paw", "RH_paw"):
        assert {f"r5/{g}", "carpet"} in pairs
    for g in ("bumper", "head", "LF_paw", "RH_paw"):
        assert {"ball", f"r5/{g}"} in pairs
    for g in ("carpet", "wall_xpos", "goal_yellow_back", "goal_skyblue_left"):
        assert {"ball", g} in pairs
    assert sum("ball" in p and any(g.endswith("_pole") for g in p) for p in pairs) == 4
    assert {"r0/bumper", "r7/bumper"} in pairs and {"r0/bumper", "r7/LF_paw"} in pairs
    assert {"r0/bumper", "r0/LF_paw"} not in pairs  # no self-collision
    assert not any(g.startswith("wall") and "ball" not in p for p in pairs for g in p)
    none = build_scene(2, robot_contact="none").model
    assert not any("bumper" in g and "ball" not in p for p in _pairs(none) for g in p)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="num_robots"):
        build_scene(9)
    with pytest.raises(ValueError, match="robot_contact"):
        build_scene(1, robot_contact="all")
    with pytest.raises(ValueError, match="mjx_contacts is 0"):
        build_scene(1, mjx_contacts=0)


def test_mjx_culling_keeps_every_touching_contact():
    """Three robots in a scrum around the ball, the third lying on its side: MJX with its
    pair groups culled to ``mjx_pairs`` and its contacts to the default ``mjx_contacts``
    finds exactly the penetrating contacts that C MuJoCo finds, carpet contacts included."""
    scene = build_scene(3, mjx_pairs=10)
    assert len(scene.model.pair_geom1) > 40  # 24 bumper-paw and 12 ball-paw pairs: culled
    qpos = scene.place(np.array([[0.09, 0.08, math.pi], [-0.09, 0.06, 0.0],
                                 [0.0, 0.2, -math.pi / 2]]), (0.0, 0.0))
    side = scene.robot_qpos(2).start
    # rolled 90 degrees about its long axis, the 0.1 m wide torso box 5 mm into the carpet
    qpos[side + 2] = 0.045
    yaw, roll = -math.pi / 2, math.pi / 2
    quat = np.empty(4)
    mujoco.mju_mulQuat(quat, np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]),
                       np.array([math.cos(roll / 2), math.sin(roll / 2), 0, 0]))
    qpos[side + 3 : side + 7] = quat
    mx = mjx.put_model(scene.model)
    d = mjx.make_data(mx).replace(qpos=jnp.asarray(qpos))
    d = jax.jit(lambda d: mjx.collision(mx, mjx.kinematics(mx, d)))(d)
    unlimited = mjx.make_data(mjx.put_model(build_scene(3, mjx_contacts=None).model))
    assert d._impl.contact.dist.size < unlimited._impl.contact.dist.size - 30
    c = mujoco.MjData(scene.model)
    c.qpos[:] = qpos
    mujoco.mj_forward(scene.model, c)

    def touching(geoms, dists):
        return {tuple(sorted(map(int, g))) for g, x in zip(geoms, dists, strict=True) if x < 0}

    got = touching(np.asarray(d._impl.contact.geom), np.asarray(d._impl.contact.dist))
    want = touching(c.contact.geom[: c.ncon], c.contact.dist[: c.ncon])
    names = {scene.model.geom(g).name for pair in want for g in pair}
    # robots touch the ball and each other, the third lies on the carpet
    assert {"ball", "r2/torso", "carpet"} <= names and len(want) >= 8, names
    assert got == want


def test_rolling_ball_decelerates_as_stated():
    """A rolling ball (spin matching its speed) on the carpet, converged solver."""
    scene = build_scene(1, "accurate")
    m, d = scene.model, mujoco.MjData(scene.model)
    d.qpos[:], d.ctrl[:] = scene.stand_qpos, scene.stand_ctrl
    d.qpos[1] = 1.0  # away from the robot
    d.qvel[0], d.qvel[4] = 1.5, 1.5 / 0.042
    ts, vs = [], []
    while d.time < 1.2:
        mujoco.mj_step(m, d)
        ts.append(d.time)
        vs.append(d.qvel[0])
    ts, vs = np.array(ts), np.array(vs)
    keep = ts > 0.2
    decel = -np.polyfit(ts[keep], vs[keep], 1)[0]
    assert decel == pytest.approx(BALL_DECEL, rel=0.1)


@pytest.mark.parametrize("settings", ["accurate", SCENE_FAST])
def test_ball_bounces_off_a_wall_with_the_stated_restitution(settings):
    """Without gravity (no carpet contact, no spin) the ball flown into a wall comes back
    with BALL_RESTITUTION of its speed: the closed form of the spring-damper, at the
    scene's settings and the converged ones. MuJoCo's default contact returns about 0.2."""
    scene = build_scene(1, settings)
    m = scene.model
    m.opt.gravity[:] = 0.0
    for speed in (0.3, 0.7, 1.5, 3.0):
        d = mujoco.MjData(m)
        d.qpos[:] = scene.stand_qpos
        d.qpos[0:3] = 0.0, 1.9, 0.15  # 8 cm before the +y wall, above the carpet
        d.qvel[1] = speed
        while d.time < 0.5:
            mujoco.mj_step(m, d)
        assert -d.qvel[1] / speed == pytest.approx(BALL_RESTITUTION, abs=0.05), speed


def test_restitution_solref_closed_form():
    k, b = restitution_solref(0.5, stiffness=1e4, impedance=1.0)
    zeta = -b / 2 / math.sqrt(-k)
    assert math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)) == pytest.approx(0.5)
    with pytest.raises(ValueError, match="restitution is 1.2"):
        restitution_solref(1.2)


def test_eight_robots_and_ball_stay_finite_10s_in_64_worlds(scene8):
    m = scene8.model
    rng = np.random.default_rng(0)
    worlds, steps = 64, int(10.0 / m.opt.timestep)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty((worlds, mujoco.mj_stateSize(m, spec)))
    d = mujoco.MjData(m)
    for w in range(worlds):
        d.qpos[:], d.qvel[:] = scene8.stand_qpos, 0.0
        for i in range(8):  # robots jostled toward the centre, the ball kicked among them
            q = scene8.robot_qpos(i)
            d.qpos[q.start : q.start + 2] *= rng.uniform(0.2, 0.6)
        d.qvel[:2] = rng.uniform(-2.0, 2.0, 2)
        mujoco.mj_forward(m, d)
        mujoco.mj_getState(m, d, state[w], spec)
    ctrl = scene8.stand_ctrl + rng.normal(0, 0.3, (worlds, 1, m.nu))  # odd postures
    ctrl = np.repeat(ctrl, steps, axis=1)
    datas = [mujoco.MjData(m) for _ in range(os.cpu_count() or 1)]
    states, _ = mj_rollout.rollout(m, datas, state, ctrl)
    assert np.isfinite(states).all()
    assert states.shape[1] == steps


def test_mjx_loads_and_steps(scene8):
    """MJX takes the 8-robot model; one jitted step of the 1-robot scene (its compile is
    the cost: ~50 s on a 2-core CPU, more robots take minutes) agrees with C MuJoCo."""
    mjx.put_model(scene8.model)
    scene = build_scene(1)
    mx = mjx.put_model(scene.model)
    qpos = scene.stand_qpos.copy()
    qpos[scene.robot_qpos(0).start + 2] += 0.002  # dropping onto the carpet: contacts act
    data = mjx.make_data(mx).replace(qpos=jnp.asarray(qpos), ctrl=jnp.asarray(scene.stand_ctrl))
    data = jax.jit(mjx.step)(mx, data)
    c = mujoco.MjData(scene.model)
    c.qpos[:], c.ctrl[:] = qpos, scene.stand_ctrl
    mujoco.mj_step(scene.model, c)
    assert np.isfinite(np.asarray(data.qvel)).all()
    np.testing.assert_allclose(np.asarray(data.qpos), c.qpos, atol=1e-4)
    np.testing.assert_allclose(np.asarray(data.qvel), c.qvel, atol=2e-2)
