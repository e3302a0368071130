"""The robot tick on rendered frames: traced once, sane on glitches, localizes from
what it sees, and scans when lost."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax.agent import AgentConfig, Sensors, make_agent, tick
from aibojax.agent.belief_input import HELD_BALL
from aibojax.agent.sensors import body_height, camera_in_robot_frame
from aibojax.belief import model as wmlib
from aibojax.robot import constants as C
from aibojax.robot.head import look_at
from aibojax.sim.closed_loop import empty_inbox
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.types import GameInfo
from aibojax.vision import render
from aibojax.vision.default_tables import load_default_tables

LEGS = jnp.asarray(C.STAND_LEG_JOINTS, jnp.float32)
HEAD = jnp.asarray(C.STAND_HEAD_JOINTS, jnp.float32)
GRAVITY = jnp.array([0.0, 0.0, -1.0])


@pytest.fixture(scope="module")
def agent():
    player = pl.make_default_player(tsdlib.build_tsd())
    return make_agent(player, load_default_tables(), AgentConfig())


def _game(t):
    return GameInfo(time=jnp.float32(t), own_score=jnp.int32(0), opp_score=jnp.int32(0),
                    attack_sign=jnp.float32(1.0), player_index=jnp.int32(1),
                    seed=jnp.uint32(0))


def _sensors(image, head=HEAD, odometry=(0.0, 0.0, 0.0), chin=False):
    return Sensors(image=image, leg_joints=LEGS, head_joints=head, gravity=GRAVITY,
                   odometry=jnp.asarray(odometry, jnp.float32), inbox=empty_inbox(),
                   chin=jnp.asarray(chin), oracle_pose=jnp.full(3, jnp.nan))


def _frame(pose, head=HEAD, key=0, ball=None):
    cam = camera_in_robot_frame(LEGS, head, GRAVITY)
    ball = [pose[0] + 0.8, pose[1]] if ball is None else ball
    scene = render.Scene(robot_pose=jnp.asarray(pose, jnp.float32), robot_from_camera=cam,
                         ball=jnp.array([ball[0], ball[1], 0.042]),
                         robots=jnp.zeros((1, 3)), robot_team=jnp.zeros(1, jnp.int32),
                         robot_mask=jnp.zeros(1, bool), gain=jnp.float32(1.0))
    return render.render(scene, render.default_render_params(), jax.random.key(key)).image


def test_tick_traced_once_and_glitches_are_safe(agent):
    step = jax.jit(chex.assert_max_traces(agent.step, n=1))
    state = agent.init(jax.random.key(0), pl.named_strategy("fuzzy_tsd"), 0)
    image = _frame((-1.0, 0.3, 0.2))
    for t in range(3):
        state, cmd = step(state, _sensors(image), _game(t / 30))
    chex.assert_tree_all_finite((state.belief, cmd))
    black = jnp.zeros_like(image)
    state, cmd = step(state, _sensors(black), _game(0.2))
    chex.assert_tree_all_finite(cmd)
    nan = _sensors(image, odometry=(np.nan, 0.0, 0.0))
    state, cmd = step(state, nan, _game(0.3))
    chex.assert_tree_all_finite((state.belief, cmd))
    assert bool(state.lost), "a frame with a NaN sensor reads as lost"
    assert bool(cmd.looking)


def test_lost_robot_scans_and_turns(agent):
    step = jax.jit(agent.step)
    state = agent.init(jax.random.key(1), pl.named_strategy("fuzzy_tsd"), 0)
    black = jnp.zeros((C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), jnp.uint8)
    pans = []
    for t in range(20):
        state, cmd = step(state, _sensors(black), _game(t / 30))
        pans.append(float(cmd.head_pan))
        assert bool(state.lost)
        assert float(cmd.turn) > 0 and float(cmd.speed) == 0.0
    assert max(pans) - min(pans) > 1.0, "the head sweeps while lost"


def test_lost_robot_that_sees_the_ball_scans_unless_it_plays_it():
    """Lost (a spread over a zero threshold) with the ball in view 0.8 m ahead, a robot
    whose player does not play the ball (``lost_plays_ball`` off: the waypoint walk) stops
    and turns to scan instead of walking on blind."""
    config = AgentConfig(lost_spread=0.0, lost_plays_ball=False)
    agent = make_agent(pl.make_default_player(tsdlib.build_tsd()), load_default_tables(), config)
    step = jax.jit(agent.step)
    state = agent.init(jax.random.key(3), pl.named_strategy("fuzzy_tsd"), 0)
    image = _frame((-1.0, 0.3, 0.0))
    for t in range(4):
        state, cmd = step(state, _sensors(image), _game(t / 30))
    assert bool(state.lost) and bool(state.ball_seen)
    assert float(cmd.speed) == 0.0 and float(cmd.turn) == pytest.approx(config.scan_turn)


def test_tick_localizes_from_rendered_frames(agent):
    """A standing robot that turns its head over landmarks localizes from the frames."""
    step = jax.jit(agent.step)
    pose = np.array([-1.2, -0.6, 0.4])
    state = agent.init(jax.random.key(2), pl.named_strategy("fuzzy_tsd"), 0)
    frames = []
    for k, pan in enumerate(np.linspace(-1.4, 1.4, 8)):
        head = HEAD.at[1].set(pan).at[2].set(0.0).at[0].set(-0.1)
        frames.append((head, _frame(pose, head, key=k)))
    for t in range(60):
        head, image = frames[t % len(frames)]
        state, _ = step(state, _sensors(image, head), _game(t / 30))
    est, spread = agent.localizer.estimate(state.loc)
    err = np.linalg.norm(np.asarray(est[:2]) - pose[:2])
    assert err < 0.3, f"position error {err:.2f} m (spread {np.asarray(spread)})"
    # Vision's bearings here are within 0.01 rad of the truth; PLPDL's independent heading
    # density settles 0.21 rad off (measured 2026-12-16), so the bound is 0.25 rad.
    assert abs((float(est[2]) - pose[2] + np.pi) % (2 * np.pi) - np.pi) < 0.25


def test_ball_felt_at_the_chin_is_held_without_seeing_it(agent):
    """With the camera blind (black frames), the chin sensor alone puts the ball under
    the chin in the belief, and the player holds it and dribbles at the goal ahead."""
    step = jax.jit(agent.step)
    state = agent.init(jax.random.key(3), pl.named_strategy("fuzzy_tsd"), 0,
                       jnp.array([0.5, 0.0, 0.0]))
    black = jnp.zeros((C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), jnp.uint8)
    state, cmd = step(state, _sensors(black), _game(0.0))
    assert not bool(wmlib.usable(state.belief)[wmlib.BALL]) and not bool(cmd.owns_ball)
    for t in range(1, 4):
        state, cmd = step(state, _sensors(black, chin=True), _game(t / 30))
    assert not bool(state.ball_seen)
    np.testing.assert_allclose(state.belief.rel[wmlib.BALL], HELD_BALL, atol=1e-6)
    assert bool(wmlib.usable(state.belief)[wmlib.BALL])
    assert bool(cmd.owns_ball) and int(cmd.kick) < 0
    assert float(cmd.speed) > 0.1 and abs(float(cmd.direction)) < 0.1


def test_robot_near_the_ball_stops_to_sweep_when_it_has_seen_no_landmark(agent):
    """``relocalize_after`` s after the last goal or beacon, a localizing robot sweeps its
    head once (``scan_period``), standing, and then plays on; the oracle never does; a
    kick already chosen is never held up."""
    cfg = agent.config
    wait, sweep = cfg.relocalize_after, cfg.scan_period
    due = [bool(agent._relocalize_due(jnp.float32(a))) for a in
           (0.0, wait - 0.1, wait + 0.1, wait + sweep - 0.1, wait + sweep + 0.1,
            2 * wait + sweep + 0.1)]
    assert due == [False, False, True, True, False, True]
    oracle = make_agent(agent.player, agent.tables, AgentConfig(localization="oracle"))
    assert not bool(oracle._relocalize_due(jnp.float32(wait + 0.1)))
    walk = pl.Command(direction=jnp.float32(0.3), speed=jnp.float32(0.8), turn=jnp.float32(0.2),
                      owns_ball=jnp.bool_(False), head_pan=jnp.float32(0.0),
                      kick=jnp.int32(-1), kick_angle=jnp.float32(0.0), role=jnp.int32(1),
                      looking=jnp.bool_(False))
    yes, no = jnp.bool_(True), jnp.bool_(False)
    pans = [float(tick._active_perception(walk, no, yes, yes, jnp.float32(t), cfg).head_pan)
            for t in np.linspace(0.0, sweep, 9)]
    held = tick._active_perception(walk, no, yes, yes, jnp.float32(0.5), cfg)
    assert float(held.speed) == 0.0 and float(held.turn) == 0.0 and bool(held.looking)
    assert max(pans) - min(pans) > 2.0, "one sweep covers the pan range"
    kick = tick._active_perception(walk.replace(kick=jnp.int32(0)), no, yes, yes,
                                   jnp.float32(0.5), cfg)
    assert int(kick.kick) == 0 and float(kick.speed) == pytest.approx(0.8)


def test_a_near_ball_unseen_for_a_while_is_looked_for_at_the_feet(agent):
    """A ball believed 0.32 m away and not seen since: within ``search_near_after`` s the
    head tracks it where the belief holds it; after that it looks down at ground points
    sweeping across in front of the robot (``tick.NEAR_SEARCH``). Rendered and run
    through vision, a ball 0.35 m ahead is found with the head on a search point and
    not with the standing head (its camera sees no ground that near)."""
    step = jax.jit(agent.step)
    cfg = agent.config
    state = agent.init(jax.random.key(4), pl.named_strategy("fuzzy_tsd"), 0, jnp.zeros(3))
    ball = jnp.array([0.3, 0.1])
    wm = state.belief
    state = state.replace(belief=wm.replace(
        rel=wm.rel.at[wmlib.BALL].set(ball), abs=wm.abs.at[wmlib.BALL].set(ball),
        last_update=wm.last_update.at[wmlib.BALL].set(0.0),
        reliability0=wm.reliability0.at[wmlib.BALL].set(0.9)))
    black = jnp.zeros((C.CAMERA_HEIGHT, C.CAMERA_WIDTH, 3), jnp.uint8)
    early, _ = step(state, _sensors(black), _game(cfg.search_near_after - 0.5))
    assert bool(early.look_valid)
    np.testing.assert_allclose(early.look, ball, atol=1e-3)
    looks = []
    for t in cfg.search_near_after + np.linspace(0.1, cfg.scan_period, 6):
        searching, _ = step(state, _sensors(black), _game(t))
        assert bool(searching.look_valid)
        looks.append(np.asarray(searching.look))
    looks = np.array(looks)
    np.testing.assert_allclose(looks[:, 0], tick.NEAR_SEARCH[0])
    assert np.abs(looks[:, 1]).max() <= tick.NEAR_SEARCH[1] + 1e-6
    assert np.ptp(looks[:, 1]) > tick.NEAR_SEARCH[1], "the search sweeps across"
    body = jnp.eye(4).at[2, 3].set(body_height(LEGS, GRAVITY))
    down, reach = look_at(jnp.array([tick.NEAR_SEARCH[0], 0.0]), body)
    assert bool(reach)
    fresh = agent.init(jax.random.key(5), pl.named_strategy("fuzzy_tsd"), 0, jnp.zeros(3))
    feet = (0.35, 0.05)
    for head, found in ((down, True), (HEAD, False)):
        image = _frame((0.0, 0.0, 0.0), head, ball=feet)
        seen, _ = step(fresh, _sensors(image, head), _game(0.0))
        assert bool(seen.ball_seen) == found, (head, found)
