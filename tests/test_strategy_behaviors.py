"""Behaviours: slot assignment against SciPy's linear_sum_assignment, grabbing toward the
predicted ball against a fine-step NumPy simulation, shot selection, and the default
player's decisions (looking, holding, kicking) in set situations."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from aibojax.belief import model as wmlib
from aibojax.belief.prediction import ball_after, intercept_point
from aibojax.comm.message import Inbox, empty_message
from aibojax.strategy import behaviors as bh
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.types import BeliefInput


def test_assign_slots_is_optimal_and_fills_priority_slots():
    rng = np.random.default_rng(0)
    assign = jax.jit(bh.assign_slots)
    for trial in range(30):
        pos = rng.uniform(-2.5, 2.5, (4, 2)).astype(np.float32)
        tgt = rng.uniform(-2.5, 2.5, (4, 2)).astype(np.float32)
        alive = rng.random(4) < 0.75
        alive[rng.integers(4)] |= trial % 2 == 0
        if not alive.any():
            continue
        slots = np.asarray(assign(jnp.asarray(pos), jnp.asarray(alive), jnp.asarray(tgt)))
        n = alive.sum()
        assert sorted(slots[alive]) == list(range(n))  # the first n slots, once each
        cost = np.linalg.norm(pos[:, None] - tgt[None], axis=-1)
        if alive[0]:
            cost[1:, 0] += 5.0  # the goalie keeps slot 0 while alive
        live = np.flatnonzero(alive)
        r, c = linear_sum_assignment(cost[np.ix_(live, np.arange(n))])
        best = cost[live[r], c].sum()
        np.testing.assert_allclose(cost[live, slots[live]].sum(), best, rtol=1e-5)


def test_grabber_is_the_closest_alive_field_player():
    pos = jnp.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.2, 0.1]])
    slots = jnp.array([0, 1, 2, 3])
    ball = jnp.array([0.1, 0.0])
    no = jnp.zeros(4, bool)
    assert int(bh.grabber(pos, jnp.ones(4, bool), slots, ball, jnp.asarray(False), no)) == 3
    assert int(bh.grabber(pos, jnp.ones(4, bool), slots, ball, jnp.asarray(True), no)) == 0
    alive = jnp.array([True, True, True, False])  # the closest is dead
    assert int(bh.grabber(pos, alive, slots, ball, jnp.asarray(False), no)) == 1
    holding = jnp.array([False, False, True, False])
    assert int(bh.grabber(pos, jnp.ones(4, bool), slots, ball, jnp.asarray(False),
                          holding)) == 2


def test_intercept_point_meets_the_ball():
    """Reference: step a NumPy ball at 1 ms and find when a robot walking straight at
    ``speed`` could first be where the ball is."""
    decel, speed = 0.6, 0.3
    robot, ball, vel = np.array([0.0, -1.0]), np.array([-1.0, 0.0]), np.array([0.8, 0.0])
    got = np.asarray(intercept_point(jnp.asarray(robot), jnp.asarray(ball), jnp.asarray(vel),
                                     speed, decel, iterations=20))
    t = np.arange(0, 10, 1e-3)
    v = np.maximum(0.8 - decel * t, 0.0)
    x = -1.0 + np.cumsum(v) * 1e-3
    reach = np.linalg.norm(np.stack([x, np.zeros_like(x)], 1) - robot, axis=1) <= speed * t
    want = np.array([x[np.argmax(reach)], 0.0])
    np.testing.assert_allclose(got, want, atol=5e-3)
    # Closed form of the stop position.
    stop, v_end = ball_after(jnp.asarray(ball), jnp.asarray(vel), 100.0, decel)
    np.testing.assert_allclose(float(stop[0]), -1.0 + 0.8**2 / (2 * decel), atol=1e-5)
    assert float(jnp.linalg.norm(v_end)) == 0.0


@pytest.mark.parametrize("bearing_deg,dist,name", [
    (0, 2.5, "straight"), (5, 0.8, "chest"), (40, 2.0, "left"), (-45, 1.0, "right"),
    (100, 1.5, "head"), (-120, 1.5, "head")])
def test_shot_selection(bearing_deg, dist, name):
    kick, angle = bh.select_shot(jnp.deg2rad(bearing_deg), jnp.float32(dist))
    assert bh.KICK_NAMES[int(kick)] == name
    if name == "head":  # mirrored toward the goal's side
        assert np.sign(float(angle)) == np.sign(bearing_deg)


# -- the default player ------------------------------------------------------------------
TSD = tsdlib.build_tsd()
PLAYER = pl.make_default_player(TSD)


@jax.jit
@chex.assert_max_traces(n=1)
def _decide(params, wm, game):
    return PLAYER.decide(params, wm, game)


def _world(pose, ball_rel=None, t=5.0, goal_rel=None):
    """A world model that has seen the ball (and the sky-blue goal) at ``t``."""
    wm = PLAYER.init()
    rel = jnp.zeros((wmlib.NUM_SLOTS, 2))
    seen = jnp.zeros(wmlib.NUM_SLOTS, bool)
    if ball_rel is not None:
        rel = rel.at[0].set(jnp.asarray(ball_rel, jnp.float32))
        seen = seen.at[0].set(True)
    if goal_rel is not None:
        rel = rel.at[wmlib.GOALS.start + 1].set(jnp.asarray(goal_rel, jnp.float32))
        seen = seen.at[wmlib.GOALS.start + 1].set(True)
    per = BeliefInput(time=jnp.float32(t), pose=jnp.asarray(pose, jnp.float32),
                         pose_reliability=jnp.float32(0.8), rel=rel, seen=seen,
                         reliability=jnp.full(wmlib.NUM_SLOTS, 0.9))
    msgs = jax.tree.map(lambda x: jnp.stack([x] * 3), empty_message())
    inbox = Inbox(messages=msgs, received=jnp.zeros(3, bool), mate_dead=jnp.zeros(3, bool))
    return jax.jit(wmlib.integrate)(wm, per, inbox)


def _game(index=1, t=5.0):
    return pl.GameInfo(time=jnp.float32(t), own_score=jnp.int32(0), opp_score=jnp.int32(0),
                       attack_sign=jnp.float32(1.0), player_index=jnp.int32(index),
                       seed=jnp.uint32(0))


def test_player_looks_when_the_ball_is_unreliable():
    cmd = _decide(pl.named_strategy("fuzzy_tsd"), _world([0.0, 0.0, 0.0]), _game())
    assert bool(cmd.looking) and float(cmd.speed) == 0.0 and float(cmd.turn) != 0.0
    cmd2 = _decide(pl.named_strategy("fuzzy_tsd"), _world([0.0, 0.0, 0.0]), _game(t=5.4))
    assert float(cmd2.head_pan) != float(cmd.head_pan)  # the head sweeps


def test_player_holding_near_goal_shoots_and_far_dribbles():
    near = _decide(pl.named_strategy("fuzzy_tsd"), _world([1.7, 0.0, 0.0], [0.12, 0.0]),
                   _game())
    assert not bool(near.looking)
    assert bh.KICK_NAMES[int(near.kick)] == "chest"  # goal ahead, 1.0 m away
    far = _decide(pl.named_strategy("fuzzy_tsd"), _world([-1.5, 0.0, 0.0], [0.12, 0.0]),
                  _game())
    assert int(far.kick) == bh.NO_KICK and bool(far.owns_ball) and float(far.speed) > 0


def test_player_grabs_a_ball_it_sees():
    cmd = _decide(pl.named_strategy("all_attack"), _world([0.0, 0.0, 0.0], [1.0, 0.5]),
                  _game(index=3))
    assert not bool(cmd.looking) and float(cmd.speed) > 0.5
    assert 0.0 < float(cmd.direction) < np.pi / 2  # toward the ball, ahead and left
    assert int(cmd.role) != tsdlib.GOALIE


def test_decide_vmaps_over_a_team():
    wms = jax.tree.map(lambda *x: jnp.stack(x), *[_world([x, 0.0, 0.0], [0.5, 0.0])
                                                   for x in (-2.4, -1.0, 0.0, 1.0)])
    games = jax.tree.map(lambda *x: jnp.stack(x), *[_game(i) for i in range(4)])
    params = jax.tree.map(lambda x: jnp.stack([x] * 4), pl.named_strategy("fuzzy_tsd"))
    cmds = jax.jit(jax.vmap(PLAYER.decide))(params, wms, games)
    chex.assert_shape(cmds.speed, (4,))
    assert int(cmds.role[0]) == tsdlib.GOALIE


def test_strategy_levels_come_from_their_source():
    game = _game(t=19 * 60.0).replace(own_score=jnp.int32(0), opp_score=jnp.int32(2))
    a = pl.attack_level(pl.named_strategy("fuzzy_tsd"), TSD, game)
    np.testing.assert_allclose(float(a), float(tsdlib.lookup(TSD, -2, 19, 0.5)[0]))
    assert float(pl.attack_level(pl.named_strategy("all_defence"), TSD, game)) == 0.0
    r1 = pl.attack_level(pl.named_strategy("random"), TSD, game)
    r2 = pl.attack_level(pl.named_strategy("random"), TSD, game.replace(time=game.time + 1))
    r3 = pl.attack_level(pl.named_strategy("random"), TSD, game.replace(time=game.time + 11))
    assert float(r1) == float(r2) != float(r3)  # held for 10 s, then redrawn
    with pytest.raises(ValueError, match="strategy 'nope'"):
        pl.named_strategy("nope")


def _pose_after(target_rel, turn):
    """NumPy reference: ball-frame helper, the robot moved to ``target_rel`` (robot frame)
    and turned by ``turn``: the transform of robot-frame points into its new frame."""
    c, s = np.cos(turn), np.sin(turn)
    return lambda p: np.array([[c, s], [-s, c]]) @ (np.asarray(p) - np.asarray(target_rel))


@pytest.mark.parametrize("seed", range(6))
def test_approach_kick_spot_puts_the_ball_on_the_kick_and_the_kick_on_the_goal(seed):
    """The approach's end point (a robot already behind the ball walks straight to it,
    turning by the remaining aim) has the ball at the forward kick's spot, and the kick's
    direction from there passes through the goal centre (NumPy geometry)."""
    rng = np.random.default_rng(seed)
    approach = jax.jit(bh.approach_kick)
    ball = np.array([rng.uniform(0.5, 1.5), rng.uniform(-0.3, 0.3)], np.float32)
    # The goal beyond the ball within 30 degrees of the robot's line to it: the robot is
    # behind the ball.
    a = np.arctan2(ball[1], ball[0]) + rng.uniform(-0.5, 0.5)
    goal = ball + rng.uniform(1.0, 2.0) * np.array([np.cos(a), np.sin(a)], np.float32)
    out = approach(jnp.asarray(ball), jnp.asarray(goal), jnp.float32(0.0))
    # far from the spot: still walking
    shot = np.arctan2(*(goal - ball)[::-1])
    spot, angle = np.asarray(bh.KICK_SPOT), 0.0  # the forward kick
    assert int(out.kick) == bh.NO_KICK
    # The robot at the spot, turned so the kick points along the shot:
    turn = shot - angle
    c, s = np.cos(turn), np.sin(turn)
    target = ball - np.array([[c, -s], [s, c]]) @ spot
    to_new = _pose_after(target, turn)
    np.testing.assert_allclose(to_new(ball), spot, atol=1e-5)
    g = to_new(goal) - spot  # the ball's way to the goal, in the robot's new frame
    assert np.degrees(abs(np.arctan2(g[1], g[0]) - angle)) < 1e-3
    # The walk heads straight for that point (omnidirectionally) and turns toward the aim
    # on the way, never faster than the walk turns the right way.
    direction = np.arctan2(target[1], target[0])
    np.testing.assert_allclose(float(out.walk.direction), direction, atol=1e-4)
    assert np.sign(float(out.walk.turn)) == np.sign(turn)
    assert abs(float(out.walk.turn)) <= bh.MAX_TURN + 1e-6


def test_approach_kick_fires_only_on_the_spot_and_walks_around_a_ball_behind():
    approach = jax.jit(bh.approach_kick)
    spot = np.asarray(bh.KICK_SPOT)
    goal = spot + np.array([2.0, 0.0], np.float32)
    on = approach(jnp.asarray(spot), jnp.asarray(goal), jnp.float32(0.0))
    assert int(on.kick) == bh.STRAIGHT and float(on.walk.speed) < 1e-4
    tol = np.asarray(bh.SPOT_TOLERANCE)
    for off in ([1.5 * tol[0], 0.0], [0.0, 1.5 * tol[1]], [0.0, -1.5 * tol[1]]):
        ball = spot + np.asarray(off, np.float32)
        assert int(approach(jnp.asarray(ball), jnp.asarray(goal), jnp.float32(0.0)).kick) == -1
    rolling = approach(jnp.asarray(spot), jnp.asarray(goal), jnp.float32(1.0))
    assert int(rolling.kick) == bh.NO_KICK
    # 6 mm left of the spot the kick goes KICK_TURN * 6 mm (about 8 degrees) left: it
    # fires for a goal that far left, not for one as far right (16 degrees off).
    left = spot + np.array([0.0, 0.006], np.float32)
    turn = bh.KICK_TURN * 0.006
    assert np.degrees(turn) == pytest.approx(7.8, abs=0.05)
    for side, fires in ((1, True), (-1, False)):
        aim = left + 2.0 * np.array([np.cos(side * turn), np.sin(side * turn)], np.float32)
        out = approach(jnp.asarray(left), jnp.asarray(aim), jnp.float32(0.0))
        assert (int(out.kick) == bh.STRAIGHT) == fires, side
        assert float(out.angle) == pytest.approx(turn, abs=1e-5)
    # A ball behind the robot, goal ahead: the robot must come around it, and walks to a
    # point beside and behind the ball, not through it.
    ball = np.array([-0.3, 0.02], np.float32)
    out = approach(jnp.asarray(ball), jnp.asarray(ball + np.array([2.0, 0.0], np.float32)),
                   jnp.float32(0.0))
    assert int(out.kick) == bh.NO_KICK
    d = float(out.walk.direction)
    assert abs(d) > np.pi / 2 and abs(np.sin(d)) > 0.3, np.degrees(d)


def test_approach_kick_player_kicks_instead_of_grabbing():
    kicker = pl.named_strategy("all_attack").replace(approach_kick=jnp.bool_(True))
    spot = np.asarray(bh.KICK_SPOT)
    pose = np.array([1.0, -spot[1], 0.0])
    goal = np.array([2.7, 0.0]) - pose[:2]
    near = _decide(kicker, _world(pose, spot, goal_rel=goal), _game(index=3))
    assert int(near.kick) == bh.STRAIGHT and not bool(near.owns_ball)
    # Never having seen the goal it aims at, it stops and sweeps its head up for it
    # instead of kicking; a rolling or far ball, or a goal seen lately, does not wait.
    blind = _decide(kicker, _world(pose, spot), _game(index=3))
    assert int(blind.kick) == bh.NO_KICK and bool(blind.looking)
    assert float(blind.speed) == 0.0 and float(blind.turn) == 0.0
    old, far = jnp.float32(bh.GOAL_FRESH + 0.1), jnp.float32(1.7)
    assert bool(bh.needs_goal_look(jnp.float32(0.3), jnp.float32(0.0), old, far))
    assert not bool(bh.needs_goal_look(jnp.float32(0.3), jnp.float32(1.0), old, far))
    assert not bool(bh.needs_goal_look(jnp.float32(0.8), jnp.float32(0.0), old, far))
    # Near the goal (its mouth too wide for the camera) it never waits for it.
    assert not bool(bh.needs_goal_look(jnp.float32(0.3), jnp.float32(0.0), old,
                                       jnp.float32(bh.NEAR_GOAL - 0.1)))
    grabber = _decide(pl.named_strategy("all_attack"), _world([1.0, -spot[1], 0.0], spot),
                      _game(index=3))
    assert int(grabber.kick) == bh.NO_KICK and float(grabber.speed) > 0  # walks in to grab


def test_mouth_angle_and_beside_goal():
    """The angle under which a point sees the goal mouth against the law of cosines; a
    ball beside the goal near its line is set up, one in front of it or farther out is
    shot."""
    rng = np.random.default_rng(5)
    hl, gw = 2.7, 0.8
    for p in rng.uniform([0.0, -1.8], [2.65, 1.8], (20, 2)):
        a = np.hypot(hl - p[0], gw / 2 - p[1])
        b = np.hypot(hl - p[0], -gw / 2 - p[1])
        want = np.arccos((a * a + b * b - gw * gw) / (2 * a * b))
        got = float(bh.mouth_angle(jnp.asarray(p, jnp.float32), hl, gw))
        assert got == pytest.approx(want, abs=1e-5)
    beside = jax.jit(bh.beside_goal, static_argnums=(1, 2))
    for xy, want in [((2.6, 0.8), True), ((2.5, -0.9), True), ((2.6, 0.6), True),
                     ((2.6, 0.2), False), ((2.6, 0.5), False), ((2.0, 0.8), False),
                     ((0.0, 1.5), False)]:
        assert bool(beside(jnp.asarray(xy, jnp.float32), hl, gw)) == want, xy


def _on_spot_pose(ball_xy, aim_xy):
    """(3,) the field pose from which the forward kick sends a ball at ``ball_xy`` toward
    ``aim_xy``: facing along the ball-to-aim line, the ball at ``KICK_SPOT``."""
    d = np.asarray(aim_xy) - np.asarray(ball_xy)
    heading = np.arctan2(d[1], d[0])
    c, s = np.cos(heading), np.sin(heading)
    xy = np.asarray(ball_xy) - np.array([[c, -s], [s, c]]) @ np.asarray(bh.KICK_SPOT)
    return np.r_[xy, heading]


def _with_frame(wm, t, odometry=(0.0, 0.0, 0.0)):
    """``wm`` after a frame at ``t`` that saw nothing (the robot moved by ``odometry``)."""
    per = BeliefInput(time=jnp.float32(t), pose=wm.pose, pose_reliability=jnp.float32(0.8),
                      rel=jnp.zeros((wmlib.NUM_SLOTS, 2)), seen=jnp.zeros(wmlib.NUM_SLOTS, bool),
                      reliability=jnp.full(wmlib.NUM_SLOTS, 0.9),
                      odometry=jnp.asarray(odometry, jnp.float32))
    msgs = jax.tree.map(lambda x: jnp.stack([x] * 3), empty_message())
    inbox = Inbox(messages=msgs, received=jnp.zeros(3, bool), mate_dead=jnp.zeros(3, bool))
    return jax.jit(wmlib.integrate)(wm, per, inbox)


def test_kicker_aims_by_the_goal_it_saw_not_by_its_heading():
    """On the spot for the goal as it was seen, with the pose estimate's heading 30 degrees
    off, the robot kicks while the sighting is fresh; on the spot by its pose alone (the
    goal seen long ago) it looks up for the goal first; and it fires only on a ball seen
    within ``BALL_FRESH``."""
    kicker = pl.named_strategy("all_attack").replace(approach_kick=jnp.bool_(True))
    true = _on_spot_pose([1.2, 0.3], [2.7, 0.0])
    spot = np.asarray(bh.KICK_SPOT)
    goal_seen = np.asarray(wmlib.to_robot(jnp.asarray(true, jnp.float32),
                                          jnp.asarray([2.7, 0.0])))
    off = true + np.array([0.0, 0.0, np.deg2rad(30.0)])
    fresh = _decide(kicker, _world(off, spot, goal_rel=goal_seen), _game(index=3))
    assert int(fresh.kick) == bh.STRAIGHT
    # The sighting 2 s old: by the pose alone the goal is 30 degrees off, so it turns.
    sky = wmlib.GOALS.start + 1

    def seen_at(wm, t):
        return wm.replace(last_update=wm.last_update.at[sky].set(t))

    turning = _decide(kicker, seen_at(_world(off, spot, goal_rel=goal_seen), 3.0),
                      _game(index=3))
    assert int(turning.kick) == bh.NO_KICK and float(turning.turn) < 0
    # On the spot by a right pose, the goal seen 2 s ago: it looks up before it kicks.
    look = _decide(kicker, seen_at(_world(true, spot, goal_rel=goal_seen), 3.0),
                   _game(index=3))
    assert int(look.kick) == bh.NO_KICK and bool(look.looking) and float(look.speed) == 0.0
    # A ball last seen 0.4 s ago (the head was up): no kick yet, and no look up.
    waited = _decide(kicker, _with_frame(_world(true, spot, goal_rel=goal_seen), 5.4),
                     _game(index=3, t=5.4))
    assert int(waited.kick) == bh.NO_KICK and not bool(waited.looking)


def test_kicker_looks_for_a_near_ball_it_does_not_see():
    """A ball believed on the spot but unseen for ``GONE_AFTER`` s is not there: the kicker
    looks for it (no kick, no standing at it), backing off from the spot (``BLIND_BOX``);
    sooner it still waits for it."""
    kicker = pl.named_strategy("all_attack").replace(approach_kick=jnp.bool_(True))
    true = _on_spot_pose([1.2, 0.3], [2.7, 0.0])
    spot = np.asarray(bh.KICK_SPOT)
    goal = np.asarray(wmlib.to_robot(jnp.asarray(true, jnp.float32), jnp.asarray([2.7, 0.0])))
    wm = _world(true, spot, t=5.0, goal_rel=goal)
    soon = _decide(kicker, _with_frame(wm, 6.0), _game(index=3, t=6.0))
    late = _decide(kicker, _with_frame(wm, 5.0 + bh.GONE_AFTER + 0.1),
                   _game(index=3, t=5.0 + bh.GONE_AFTER + 0.1))
    assert int(soon.kick) == bh.NO_KICK and int(late.kick) == bh.NO_KICK
    assert not bool(soon.looking) and bool(late.looking) and float(late.turn) != 0.0
    assert not bool(bh.ball_gone(jnp.float32(bh.GONE_RANGE + 0.1), jnp.float32(9.0)))
    # On the spot the ball lies where the camera does not reach: it backs off, turning.
    assert abs(abs(float(late.direction)) - np.pi) < 1e-5 and float(late.speed) > 0.0
    # One believed off to the side it looks for turning in place.
    side = _world(true, [0.3, 0.45], t=5.0, goal_rel=goal)
    turn = _decide(kicker, _with_frame(side, 5.0 + bh.GONE_AFTER + 0.1),
                   _game(index=3, t=5.0 + bh.GONE_AFTER + 0.1))
    assert bool(turn.looking) and float(turn.speed) == 0.0 and float(turn.turn) != 0.0


def test_kicker_sets_up_a_ball_beside_the_goal():
    """A ball beside the goal near its line is kicked toward the set-up point in front of
    the goal (the robot on the spot for that kick fires, though the goal is 40 degrees
    off its heading); the same placement in front of the goal waits to turn to it."""
    kicker = pl.named_strategy("all_attack").replace(approach_kick=jnp.bool_(True))
    spot = np.asarray(bh.KICK_SPOT)
    ball = np.array([2.6, 0.8])
    setup = np.asarray(bh.setup_point(2.7))
    pose = _on_spot_pose(ball, setup)
    goal = np.asarray(wmlib.to_robot(jnp.asarray(pose, jnp.float32), jnp.asarray([2.7, 0.0])))
    assert abs(np.degrees(np.arctan2(goal[1], goal[0]))) > 30
    cmd = _decide(kicker, _world(pose, spot, goal_rel=goal), _game(index=3))
    assert int(cmd.kick) == bh.STRAIGHT
    # Ball in front of the goal, the robot placed alike relative to it: no kick.
    front = pose + np.r_[np.array([2.2, 0.0]) - ball, 0.0]
    goal = np.asarray(wmlib.to_robot(jnp.asarray(front, jnp.float32), jnp.asarray([2.7, 0.0])))
    cmd = _decide(kicker, _world(front, spot, goal_rel=goal), _game(index=3))
    assert int(cmd.kick) == bh.NO_KICK


def test_team_positions_in_team_order():
    """Own entry from the pose, teammate k of the world model at the k-th other index."""
    wm = wmlib.init_world_model()
    mates = jnp.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    wm = wm.replace(pose=jnp.array([-1.0, -2.0, 0.3]), abs=wm.abs.at[wmlib.MATES].set(mates),
                    mate_dead=jnp.array([False, True, False]),
                    mate_holds_ball=jnp.array([True, False, False]),
                    reliability0=wm.reliability0.at[wmlib.MATES].set(jnp.array([1.0, 0, 1])),
                    last_update=wm.last_update.at[wmlib.MATES].set(0.0))
    team = jax.jit(bh.team_positions)
    for i in range(4):
        others = [k for k in range(4) if k != i]
        pos, alive, known, holding = map(np.asarray, team(wm, jnp.int32(i)))
        want = np.zeros((4, 2))
        want[others], want[i] = np.asarray(mates), [-1.0, -2.0]
        np.testing.assert_array_equal(pos, want)
        np.testing.assert_array_equal(alive[others], [True, False, True])
        np.testing.assert_array_equal(known[others], [True, False, True])
        np.testing.assert_array_equal(holding[others], [True, False, False])
        assert bool(alive[i]) and bool(known[i]) and not bool(holding[i])


def test_slot_ties_are_broken_alike_in_every_program():
    """Teammates believed on one spot, the own pose within 0.1 um of them: the costs tie
    up to rounding, and the assignment is the same alone, batched, and inside a larger
    program (where a compiler-ordered sum broke the ties differently), and optimal."""
    rng = np.random.default_rng(4)
    pos = np.zeros((64, 4, 2), np.float32)
    pos[:, 1] = rng.uniform(-1e-7, 1e-7, (64, 2))
    formation = tsdlib.build_tsd().formations[2]  # the balanced level's slots
    tgt = np.broadcast_to(np.asarray(formation), (64, 4, 2))
    alive = np.ones((64, 4), bool)
    alone = np.stack([np.asarray(jax.jit(bh.assign_slots)(p, a, t))
                      for p, a, t in zip(pos[:8], alive[:8], tgt[:8], strict=True)])
    batched = np.asarray(jax.jit(jax.vmap(bh.assign_slots))(pos, alive, tgt))

    def larger(p, a, t):
        own = jnp.where(jnp.arange(4)[:, None] == 1, p, jnp.zeros((4, 2)) * p)
        return bh.assign_slots(own, a, t * 1.0)

    np.testing.assert_array_equal(batched[:8], alone)
    np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(larger))(pos, alive, tgt)),
                                  batched)
    cost = np.linalg.norm(pos[0][:, None] - tgt[0][None], axis=-1) + np.r_[0, 5, 5, 5][:, None] * (
        np.arange(4) == 0)
    r, c = linear_sum_assignment(cost)
    np.testing.assert_allclose(cost[np.arange(4), alone[0]].sum(), cost[r, c].sum(), rtol=1e-6)


def test_shot_target_goes_past_a_keeper_through_the_widest_gap():
    """With opponents between the ball and the goal the aim is the direction farthest
    from both posts and from every covered direction (those passing within
    ``BLOCKER_REACH`` of an opponent), against a NumPy search over 20,001 directions;
    opponents behind the ball or not usable change nothing."""
    hl, gw = 2.7, 0.8
    target = jax.jit(bh.shot_target, static_argnums=(1, 2))

    def brute(ball, opp, ok):
        left = np.arctan2(gw / 2 - ball[1], hl - ball[0])
        right = np.arctan2(-gw / 2 - ball[1], hl - ball[0])
        a = np.linspace(right, left, 20001)
        clear = np.minimum(a - right, left - a)
        for o, v in zip(opp, ok, strict=True):
            d = np.asarray(o) - ball
            if v and d[0] > 0:
                half = np.arcsin(min(1.0, bh.BLOCKER_REACH / np.linalg.norm(d)))
                clear = np.minimum(clear, np.abs(a - np.arctan2(d[1], d[0])) - half)
        return a[np.argmax(clear)]

    cases = [((1.5, 0.1), [(2.45, 0.0), (0.0, 0.0)], [True, False]),
             ((2.0, -0.3), [(2.45, 0.05), (2.2, 0.3)], [True, True]),
             ((1.0, 0.5), [(2.45, -0.1), (0.5, 0.5)], [True, True]),  # one behind the ball
             ((0.5, -1.0), [(2.4, 0.2), (1.5, -0.5)], [True, True])]
    for ball, opp, ok in cases:
        ball = np.asarray(ball)
        aim = np.asarray(target(jnp.asarray(ball, jnp.float32), hl, gw,
                                jnp.asarray(opp, jnp.float32), jnp.asarray(ok)))
        got = np.arctan2(aim[1] - ball[1], aim[0] - ball[0])
        np.testing.assert_allclose(got, brute(ball, opp, ok), atol=2e-4)
        np.testing.assert_allclose(aim[0], hl + bh.AIM_DEPTH, atol=1e-5)
    # a keeper in the middle of the mouth: the shot goes beside it, not at it
    ball = np.array([1.5, 0.0])
    aim = np.asarray(target(jnp.asarray(ball, jnp.float32), hl, gw,
                            jnp.asarray([[2.45, 0.0]], jnp.float32), jnp.asarray([True])))
    assert abs(np.arctan2(aim[1], aim[0] - ball[0])) > np.arcsin(bh.BLOCKER_REACH / 0.95)
    free = np.asarray(target(jnp.asarray(ball, jnp.float32), hl, gw,
                             jnp.asarray([[2.45, 0.0]], jnp.float32), jnp.asarray([False])))
    np.testing.assert_allclose(free, [hl + bh.AIM_DEPTH, 0.0], atol=1e-5)


def test_shot_target_bisects_the_mouth_and_is_straight_in_from_its_line():
    """The shot's target lies ``AIM_DEPTH`` behind the goal line, on the bisector of the
    angle under which the ball sees the mouth (the two posts' bearings from the ball, by
    NumPy, are equally far from the aim's), so from any ball not set up (``beside_goal``)
    the straight line to it crosses the goal line inside the mouth; a ball on the line
    beside the middle is kicked straight in, not along the line; the robot on the spot
    for that shot kicks."""
    hl, gw = 2.7, 0.8
    target = jax.jit(bh.shot_target, static_argnums=(1, 2))
    rng = np.random.default_rng(7)
    balls = np.concatenate([rng.uniform([0.0, -1.5], [2.69, 1.5], (40, 2)),
                            [[2.6, 0.5], [2.6, -0.55], [2.3, 0.9]]])  # near a post
    for ball in balls:
        if bool(bh.beside_goal(jnp.asarray(ball, jnp.float32), hl, gw)):
            continue
        aim = np.asarray(target(jnp.asarray(ball, jnp.float32), hl, gw))
        np.testing.assert_allclose(aim[0], hl + bh.AIM_DEPTH, atol=1e-5)
        left, mid, right = (np.arctan2(p[1] - ball[1], p[0] - ball[0])
                            for p in ([hl, gw / 2], aim, [hl, -gw / 2]))
        np.testing.assert_allclose(left - mid, mid - right, atol=1e-4)
        y_cross = ball[1] + (aim[1] - ball[1]) * (hl - ball[0]) / (aim[0] - ball[0])
        assert abs(y_cross) < gw / 2, (ball, aim)
    on_line = np.array([2.65, 0.1])
    aim = np.asarray(target(jnp.asarray(on_line, jnp.float32), hl, gw))
    assert abs(np.degrees(np.arctan2(*(aim - on_line)[::-1]))) < 5.0
    kicker = pl.named_strategy("all_attack").replace(approach_kick=jnp.bool_(True))
    pose = _on_spot_pose(on_line, aim)
    goal = np.asarray(wmlib.to_robot(jnp.asarray(pose, jnp.float32), jnp.asarray([hl, 0.0])))
    cmd = _decide(kicker, _world(pose, np.asarray(bh.KICK_SPOT), goal_rel=goal), _game(index=3))
    assert int(cmd.kick) == bh.STRAIGHT
