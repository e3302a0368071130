"""The physics match on the C MuJoCo path: the referee counts goals only between the
posts, replaces an out ball at a legal point, changes ends at half time, removes a robot
that stays down and puts it back at the re-entry point, a robot whose teammate's radio
fails takes over its role (dead-link rule), and the same keys give the same match (with
or without a replay being recorded)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax import field as fieldlib
from aibojax.agent.sensors import LEG_ODOMETRY_SIGMA_THETA, LEG_ODOMETRY_SIGMA_XY
from aibojax.config import ConfigError
from aibojax.localization import LocalizationParams
from aibojax.match import physics as ph
from aibojax.match import referee
from aibojax.sim import closed_loop as loop
from aibojax.sim.scene import build_scene
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib

FIELD = fieldlib.DEFAULT_FIELD
BALL_SPEED = 1.5  # m/s toward -x
POSES = jnp.array([[-1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [1.0, -1.0, np.pi], [0.0, -1.0, np.pi]])


def test_judge_counts_goals_only_between_the_posts():
    ref = ph.RefState.kickoff(2)
    cfg = ph.PhysicsMatchConfig(per_side=1, half_seconds=3.2)
    poses = jnp.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    down = jnp.zeros(2, bool)
    x = -(FIELD.length / 2 + FIELD.ball_radius + 0.01)
    for y in np.linspace(-1.5, 1.5, 31) + 0.025:  # never on a post (float32 ties)
        new, ev = ph.judge(ref, jnp.array([x, y]), poses, down, down, jnp.array([0, 1]), cfg)
        inside = abs(y) < FIELD.goal_width / 2
        assert int(ev.goal) == (-1 if inside else 0), y
        # team 0 attacks +x in the first half: a ball in the -x goal is team 1's goal
        assert new.score.tolist() == ([0, 1] if inside else [0, 0]), y
        assert bool(ev.out) == (not inside) and bool(ev.restart) == inside, y


def test_judge_removes_a_robot_that_stays_down_and_brings_it_back():
    cfg = ph.PhysicsMatchConfig(per_side=2, half_seconds=100.0, down_seconds=0.32,
                                removal_seconds=0.64)  # 10 and 20 frames
    judge = jax.jit(lambda r, f: ph.judge(r, jnp.array([0.5, 0.4]), POSES, f,
                                          jnp.zeros(4, bool), jnp.array([0, 0, 1, 1]), cfg))
    ref, placed = ph.RefState.kickoff(4), []
    fallen = jnp.array([False, True, False, False])  # robot 1 never gets up
    for _ in range(40):
        ref, ev = judge(ref, fallen)
        placed.append((int(ref.frame), np.asarray(ev.place), np.asarray(ev.place_pose)))
        if int(ref.frame) == 5:  # robot 3 goes down for less than the limit
            fallen = fallen.at[3].set(True)
        if int(ref.frame) == 12:
            fallen = fallen.at[3].set(False)
    events = [(f, np.flatnonzero(p).tolist()) for f, p, _ in placed if p.any()]
    # down for 11 frames (> 10) at frame 11: parked; back 20 frames later; robot 3 never
    assert events == [(11, [1]), (31, [1])]
    np.testing.assert_allclose(placed[10][2][1], referee.park_poses(4)[1])
    # team 0 attacks +x in the first half: re-entry in its own half, on the side line away
    # from the ball (at +y), facing into the field
    hw = FIELD.width / 2 - referee.OUT_MARGIN
    np.testing.assert_allclose(placed[30][2][1], [-referee.REENTRY_X, -hw, np.pi / 2],
                               atol=1e-6)
    # still down after its return: counting again (9 frames by frame 40)
    assert int(ref.removals) == 1 and ref.down.tolist() == [0, 9, 0, 0]


def test_apply_events_places_robots_standing_at_rest():
    match_scene = build_scene(2)
    ev = ph.Events(goal=jnp.int32(0), out=jnp.asarray(False), restart=jnp.asarray(False),
                   ball_to=jnp.zeros(2), place=jnp.array([False, True]),
                   place_pose=jnp.array([[0.0, 0.0, 0.0], [1.0, -1.5, np.pi / 2]]))
    qpos = jnp.asarray(match_scene.stand_qpos) + 0.01
    qvel = jnp.ones(match_scene.model.nv)
    q, v = ph.apply_events(match_scene, qpos, qvel, ev)
    want = match_scene.place(np.array([[0.0, 0.0, 0.0], [1.0, -1.5, np.pi / 2]]), [0, 0])
    s0, s1 = match_scene.robot_qpos(0), match_scene.robot_qpos(1)
    np.testing.assert_allclose(q[s1], want[s1], atol=1e-6)
    np.testing.assert_array_equal(q[s0], qpos[s0])  # robot 0 and the ball untouched
    np.testing.assert_array_equal(q[:7], qpos[:7])
    assert float(jnp.abs(v[match_scene.robot_qvel(1)]).max()) == 0.0
    assert float(v[match_scene.robot_qvel(0)].min()) == 1.0


def test_config_names_the_field():
    with pytest.raises(ConfigError, match="per_side"):
        ph.PhysicsMatchConfig(per_side=5)
    with pytest.raises(ConfigError, match="down_seconds"):
        ph.PhysicsMatchConfig(down_seconds=0.0)
    with pytest.raises(ConfigError, match="'play' = 'pass'"):
        ph.PhysicsMatchConfig(play="pass")


def _on_its_back(qpos: np.ndarray, scene, i: int) -> np.ndarray:
    """qpos with robot i turned upside down about its own x axis (it lands on its back)."""
    s = scene.robot_qpos(i).start
    w, z = qpos[s + 3], qpos[s + 6]  # yaw-only quaternion (w, 0, 0, z)
    q = qpos.copy()
    q[s + 3:s + 7] = [0.0, w, z, 0.0]  # (w, 0, 0, z) * (0, 1, 0, 0)
    return q


@pytest.fixture(scope="module")
def rolled():
    """Two 2v2 matches of two 1 s halves, robots out of the way, the ball rolling toward
    the -x goal line: in world 0 into the goal, in world 1 0.9 m beside it. Robot 3 (team
    1) starts on its back (down 0.3 s: removed for 0.5 s); in world 1 the radio of team
    0's goalie (robot 0) fails."""
    match = ph.PhysicsMatch(ph.PhysicsMatchConfig(per_side=2, half_seconds=1.0,
                                                  localization="oracle", down_seconds=0.3,
                                                  removal_seconds=0.5))
    scene = match.world.scene
    robots = np.array([[1.0, 1.2, 0.0], [0.2, 1.4, 0.0], [1.0, -1.2, np.pi],
                       [0.2, -1.4, np.pi]])
    qpos = np.stack([_on_its_back(scene.place(robots, np.array([-2.2, y])), scene, 3)
                     for y in (0.0, 0.9)])
    qvel = np.zeros((2, scene.model.nv))
    qvel[:, 0] = -BALL_SPEED
    fuzzy = pl.named_strategy("fuzzy_tsd")
    radio_off = np.array([[False] * 4, [True, False, False, False]])
    params = jax.tree.map(lambda *x: jnp.stack(x), *[
        match.params(fuzzy, fuzzy, radio_off=r) for r in radio_off])
    keys = jax.random.split(jax.random.key(3), 2)
    run = lambda every: ph.run_mujoco(match, keys, params, qpos, qvel,  # noqa: E731
                                      replay_every=every, progress=False)
    return match, run(1), run(0)


def test_goal_between_the_posts_and_ball_out_beside_them(rolled):
    match, (ref, rec), _ = rolled
    assert ref.score.tolist() == [[0, 1], [0, 0]]  # team 1 scored on team 0's end
    assert ref.outs.tolist() == [0, 1]
    ball = rec["ball"][..., :2]
    # world 0: after the goal the restart puts the ball on the centre spot
    scored = int(np.argmax(rec["score"][0, :, 1] == 1))
    assert scored > 0
    np.testing.assert_allclose(ball[0, scored], 0.0, atol=0.02)
    assert np.abs(rec["pose"][0, scored, :, 0]).max() > 2.0  # goalies back in their goals
    # world 1: the ball never entered the goal, and was put back where the rule says
    out_at = int(np.argmax(np.diff(ball[1, :, 0]) > 0.2)) + 1  # the replacement's jump
    assert out_at > 1 and ball[1, out_at - 1, 0] < -FIELD.length / 2 + 0.1
    hl = FIELD.length / 2 - referee.OUT_MARGIN
    np.testing.assert_allclose(ball[1, out_at:out_at + 2], [[-hl, 0.9]] * 2, atol=0.03)
    assert referee.in_play_region(jnp.asarray(ball[1, out_at]), FIELD)


def test_half_time_changes_ends(rolled):
    match, (ref, rec), _ = rolled
    assert ref.half.tolist() == [1, 1] and ref.frame.tolist() == [2 * match.cfg.half_frames] * 2
    half = rec["half"][0]
    assert half[0] == 0 and half[-1] == 1
    # after the half-time kick-off team 0's goalie stands in the +x goal
    first = int(np.argmax(half == 1))
    assert rec["pose"][0, first, 0, 0] > 2.0 and rec["pose"][0, first, 2, 0] < -2.0


def test_a_robot_that_stays_down_is_removed_and_returns(rolled):
    match, (ref, rec), _ = rolled
    assert ref.removals.tolist() == [1, 1]
    cfg = match.cfg
    removed = rec["removed"][:, :, 3]
    for w in range(2):
        start = int(np.argmax(removed[w] > 0))
        # down from the first frame: removed once down longer than the limit
        assert start == cfg.down_frames + 1 - 1  # record k is after frame k + 1
        back = start + cfg.removal_frames
        assert removed[w, back - 1] == 1 and removed[w, back] == 0
        park = np.asarray(referee.park_poses(4)[3])
        np.testing.assert_allclose(rec["pose"][w, start:back, 3, :2], np.broadcast_to(
            park[:2], (back - start, 2)), atol=0.05)
        # parked robots stand (from the frame after the removal: a frame's commands are
        # decided before the referee judges it)
        assert rec["command"][w, start + 1:back + 1, 3, 1].max() == 0.0
        # re-entry: team 1 defends +x in the first half, the side line away from the ball
        ball_y = rec["ball"][w, back, 1]
        side = -1.0 if ball_y > 0 else 1.0
        hw = FIELD.width / 2 - referee.OUT_MARGIN
        np.testing.assert_allclose(rec["pose"][w, back, 3, :2], [referee.REENTRY_X, side * hw],
                                   atol=0.05)
        assert abs(rec["pose"][w, back, 3, 2] + side * np.pi / 2) < 0.1
        # put back upright: not down again long enough to be removed a second time
        assert rec["removed"][w, -1, 3] == 0


def test_dead_goalie_radio_role_taken_over_in_physics(rolled):
    match, (_, rec), _ = rolled
    thr = match.cfg.comm.timer_threshold
    roles = rec["role"][:, :, 1]  # team 0's field player
    # world 1: robot 0's radio failed; robot 1 flags the link dead (its LED for mate slot
    # 0 off) and takes the goalie's role; world 0: never
    assert rec["leds"][1, thr + 4:, 1, 0].sum() == 0
    assert rec["leds"][0, thr + 4:, 1, 0].all()
    assert (roles[1, thr + 4:] == tsdlib.GOALIE).all()
    assert not (roles[0] == tsdlib.GOALIE).any()


def test_same_keys_same_match_with_or_without_replay(rolled):
    _, (ref, rec), (ref_off, none) = rolled
    assert none is None
    for a, b in zip(jax.tree.leaves(ref), jax.tree.leaves(ref_off), strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_recorded_match_round_trips(rolled, tmp_path):
    from aibojax.match import replay

    match, (_, rec), _ = rolled
    one = {k: v[0] for k, v in rec.items()}
    replay.save(tmp_path / "m.npz", one, match.team, meta={"test": True})
    header, got = replay.load(tmp_path / "m.npz")
    assert header["num_robots"] == 4 and header["teams"] == [0, 0, 1, 1]
    for k in replay.FIELDS:
        np.testing.assert_array_equal(got[k], one[k])
    assert got["leds"].dtype == bool and got["score"][-1].tolist() == [0, 1]


def test_match_robots_localize_on_the_loops_calibrated_odometry(rolled):
    match = rolled[0]
    assert match.world.odometry == "legs"
    params = match.world.agent.loc_params
    assert params.odo_sigma_xy_abs == LEG_ODOMETRY_SIGMA_XY
    assert params.odo_sigma_theta_abs == LEG_ODOMETRY_SIGMA_THETA
    assert loop.localization_params("achieved") == LocalizationParams()
    with pytest.raises(ValueError, match="'wheels'"):
        loop.localization_params("wheels")


def test_placed_robots_know_where_the_referee_put_them():
    """A robot the referee teleports (kick-off after a goal, half time, parking,
    re-entry) restarts its localization at the place and its world model over, as the
    game controller's state tells it; the others keep theirs. Without it the PLPDL
    robots of a 4v4 against switched-off robots started each restart 0.4-0.8 m and 30-50
    degrees off (eval/RESULTS.md, "Restarts: robots told where they were put")."""
    match = ph.PhysicsMatch(ph.PhysicsMatchConfig(per_side=1, localization="plpdl"))
    init, _, _, _, _, reset, _, physics = ph._compiled(match)
    qpos = match.kickoff_qpos()[None]
    kin = physics.kinematics(physics.start(qpos, np.zeros((1, match.world.scene.model.nv))))
    fuzzy = pl.named_strategy("fuzzy_tsd")
    params = jax.tree.map(lambda x: x[None], match.params(fuzzy, fuzzy))
    state = init(jax.random.split(jax.random.key(0), 1), kin, params)
    moved = state.agents.belief.replace(
        rel=state.agents.belief.rel + 1.0, last_update=state.agents.belief.last_update + 5.0)
    state = state.replace(agents=state.agents.replace(belief=moved, lost=jnp.ones((1, 2), bool)))
    put = np.array([[0.0, 0.0, 0.0], [1.2, -0.7, np.pi / 2]], np.float32)
    ev = ph.Events(goal=jnp.zeros(1, jnp.int32), out=jnp.zeros(1, bool),
                   restart=jnp.zeros(1, bool), ball_to=jnp.zeros((1, 2)),
                   place=jnp.array([[False, True]]), place_pose=jnp.asarray(put)[None])
    after = reset(state, ev)
    est = jax.vmap(jax.vmap(match.world.agent.pose_estimate))(after.agents)
    before = jax.vmap(jax.vmap(match.world.agent.pose_estimate))(state.agents)
    np.testing.assert_allclose(est[0, 1], put[1], atol=0.02)
    np.testing.assert_array_equal(est[0, 0], before[0, 0])  # robot 0 was not placed
    assert after.agents.lost.tolist() == [[True, False]]
    fresh = match.world.agent.player.init()
    for got, want, kept in zip(jax.tree.leaves(after.agents.belief),
                               jax.tree.leaves(fresh), jax.tree.leaves(moved), strict=True):
        np.testing.assert_array_equal(got[0, 1], want)
        np.testing.assert_array_equal(got[0, 0], kept[0, 0])
