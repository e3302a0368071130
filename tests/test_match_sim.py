"""The batched match simulator: scripted scenarios (goals, own goals, outs, half time),
dead-link detection and role takeover, determinism, one trace, vmapping.

One compiled program (a vmapped run of ``TICKS`` ticks, traced every tick) serves every
test, so the suite compiles once.
"""

import dataclasses

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from aibojax import field as fieldlib
from aibojax.match import referee
from aibojax.match.abstract import MatchSimulator
from aibojax.match.config import MatchConfig
from aibojax.strategy import behaviors as bh
from aibojax.strategy import player as pl
from aibojax.strategy import tsd as tsdlib
from aibojax.strategy.player import named_strategy

CFG = MatchConfig(half_duration=3.0)  # 30 ticks a half
TICKS = 40
CFG_HALF_TICKS = 30
T = CFG.comm.timer_threshold
F = fieldlib.DEFAULT_FIELD
CLEAN = dict(loss_prob=0.0, bit_error_rate=0.0, num_slots=1 << 30)  # a perfect channel


@pytest.fixture(scope="module")
def sim():
    return MatchSimulator(CFG, trace_every=1)


@pytest.fixture(scope="module")
def run(sim):
    @jax.jit
    @chex.assert_max_traces(n=1)
    def run_batch(states, params):
        return jax.vmap(lambda s, p: sim.run(s, p, TICKS))(states, params)
    return run_batch


SCRIPTS = {  # match index: (ball_xy, ball_vel, half)
    3: ([2.0, 0.1], [3.0, 0.0], 0),  # into the +x goal
    4: ([-2.0, 0.0], [-3.0, 0.0], 0),  # into the -x goal
    5: ([2.0, 0.7], [3.0, 0.0], 0),  # wide of the post: out
    6: ([2.0, -0.1], [3.0, 0.0], 1),  # into the +x goal in the second half
    7: ([0.0, 1.0], [0.3, 3.0], 0),  # over the side line
}
SHOT_XY, SHOT_VEL = [1.2, 0.2], [1.8, 0.0]  # reaches the goal line after about 1 s
# Match 10: team 0's robot 1 stands with the ball on its forward kick's spot (beside the
# chin box), aiming at the +x goal; its teammates are parked, team 1 is off.
KICKER_POSE = [1.0, -float(bh.KICK_SPOT[1]), 0.0]
KICKER_BALL = [1.0 + float(bh.KICK_SPOT[0]), 0.0]
NUM_MATCHES = 3 + len(SCRIPTS) + 3


@pytest.fixture(scope="module")
def outcome(sim, run):
    fuzzy, defence = named_strategy("fuzzy_tsd"), named_strategy("all_defence")
    all_off = np.ones(8, bool)
    goalie_off = np.zeros(8, bool)
    goalie_off[0] = True
    goalie1 = np.zeros(8, bool)
    goalie1[4] = True  # team 1's goalie, defending +x in the first half
    params = [
        sim.params(fuzzy, defence, seed=0, **CLEAN),  # 0: play, perfect channel
        sim.params(fuzzy, defence, seed=1, robot_off=goalie_off, **CLEAN),  # 1: goalie off
        sim.params(fuzzy, defence, seed=2),  # 2: play, lossy channel
    ] + [sim.params(fuzzy, defence, robot_off=all_off)] * len(SCRIPTS) + [
        sim.params(fuzzy, defence, robot_off=~goalie1, **CLEAN),  # 8: goalie vs a shot
        sim.params(fuzzy, defence, robot_off=all_off),  # 9: the same shot, nobody there
        sim.params(fuzzy, defence, robot_off=np.arange(8) >= 4, **CLEAN),  # 10: kick play
    ]
    params = jax.tree.map(lambda *x: jnp.stack(x), *params)
    init = jax.jit(jax.vmap(sim.init))
    states = init(jax.random.split(jax.random.key(7), NUM_MATCHES), params)
    # Scripted matches: every robot parked on a side line, out of the ball's way.
    idx = np.array(list(SCRIPTS))
    parked = np.stack([np.linspace(-2.0, 2.0, 8), np.full(8, -1.75), np.zeros(8)], axis=1)
    ball_xy, ball_vel, half = (np.array([v[k] for v in SCRIPTS.values()]) for k in range(3))
    states = states.replace(
        poses=states.poses.at[idx].set(parked),
        ball_xy=states.ball_xy.at[idx].set(ball_xy),
        ball_vel=states.ball_vel.at[idx].set(ball_vel),
        half=states.half.at[idx].set(half),
        tick=states.tick.at[idx].set(half * sim.half_ticks),
    )
    # Matches 8 and 9: a slow straight shot at the +x goal, 0.2 m off its centre line (a
    # standing goalie's body, 0.13 m, would miss it); in 8 only the goalie plays, at its
    # kick-off place, in 9 nobody does.
    shot = np.array([8, 9])
    poses = states.poses.at[9].set(parked)
    poses = poses.at[8].set(np.where(np.arange(8)[:, None] == 4, poses[8], parked))
    states = states.replace(
        poses=poses, ball_xy=states.ball_xy.at[shot].set([SHOT_XY] * 2),
        ball_vel=states.ball_vel.at[shot].set([SHOT_VEL] * 2))
    poses = states.poses.at[10].set(np.where(np.arange(8)[:, None] == 1, KICKER_POSE, parked))
    states = states.replace(poses=poses, ball_xy=states.ball_xy.at[10].set(KICKER_BALL))
    final, trace = run(states, params)
    return dict(states=states, params=params, final=final, trace=trace, init=init)


def test_scripted_goals_are_counted_for_the_right_team(outcome):
    score = np.asarray(outcome["final"].stats.score)
    # First half: team 0 attacks +x, so a ball in the +x goal is theirs and one in the -x
    # goal (its own) is team 1's; in the second half the ends are swapped.
    np.testing.assert_array_equal(score[3], [1, 0])
    np.testing.assert_array_equal(score[4], [0, 1])
    np.testing.assert_array_equal(score[5], [0, 0])
    np.testing.assert_array_equal(score[6], [0, 1])
    np.testing.assert_array_equal(score[7], [0, 0])
    # After a goal the ball is back on the centre spot; an out ball is replaced.
    ball = np.asarray(outcome["trace"].ball_xy)
    for i in (3, 4, 6):
        first = int(np.argmax(np.asarray(outcome["trace"].score)[i].sum(axis=1) > 0))
        np.testing.assert_allclose(ball[i, first], [0.0, 0.0], atol=1e-6)
    outs = np.asarray(outcome["final"].stats.outs)
    assert outs[5] == 1 and outs[7] == 1 and outs[3] == 0
    # Side-line out, last touched by team 0: 1 m back toward team 0's goal (-x).
    x_out = 0.3 * 0.1 * 3  # roughly where it crossed; the replacement is 1 m behind
    assert ball[7, 10, 0] < x_out - 0.5
    assert abs(ball[7, 10, 1]) == pytest.approx(F.width / 2 - referee.OUT_MARGIN)


def test_goalie_blocks_a_slow_straight_shot(outcome):
    score = np.asarray(outcome["final"].stats.score)
    ball = np.asarray(outcome["trace"].ball_xy)
    # Unguarded, the shot goes in; the goalie's block stops it in front of the line and
    # the ball comes back off its body.
    np.testing.assert_array_equal(score[9], [1, 0])
    np.testing.assert_array_equal(score[8], [0, 0])
    assert ball[8, :, 0].max() < F.length / 2
    assert ball[8, -1, 0] < ball[8, :, 0].max() - 0.05
    poses = np.asarray(outcome["trace"].poses)
    assert np.linalg.norm(ball[8, :, :] - poses[8, :, 4, :2], axis=-1).min() < 0.35


def test_the_kick_play_kicks_the_ball_from_its_spot(outcome):
    # The default play (``MatchConfig.play``): the robot with the ball on its forward
    # kick's spot kicks it at the goal, where the ball lies (no grab: the spot is outside
    # the chin box); the calibrated straight kick rolls it about 1.7 m.
    assert CFG.play == "kick" and not bool(bh.holds_ball(
        jnp.asarray(bh.KICK_SPOT), jnp.asarray(True)))
    ball = np.asarray(outcome["trace"].ball_xy[10])
    assert int(outcome["final"].stats.kicks[10, 0]) >= 1
    assert int(outcome["final"].stats.possession_ticks[10].sum()) == 0
    travel = ball[:, 0] - KICKER_BALL[0]
    assert travel.max() > 1.0 or int(outcome["final"].stats.score[10, 0]) == 1, travel
    assert np.abs(ball[:, 1]).max() < 0.6


def test_the_engine_sets_every_strategys_play():
    # The play belongs to the engine's config, whatever the strategy params say.
    kicker = named_strategy("fuzzy_tsd").replace(approach_kick=jnp.bool_(True))
    for play, want in (("kick", True), ("dribble", False)):
        sim = MatchSimulator(dataclasses.replace(CFG, play=play))
        teams = sim.params(kicker, named_strategy("random")).teams
        np.testing.assert_array_equal(teams.approach_kick, [want, want])
    with pytest.raises(ValueError, match="play 'pass'"):
        pl.with_play(kicker, "pass")


def test_ball_never_leaves_field_plus_goals(outcome):
    ball = outcome["trace"].ball_xy.reshape(-1, 2)
    assert bool(jax.vmap(lambda p: referee.in_play_region(p, F))(ball).all())
    chex.assert_tree_all_finite(outcome["trace"])


def test_dead_link_flagged_at_threshold_plus_one_and_live_links_never(outcome):
    leds = np.asarray(outcome["trace"].leds)  # (B, TICKS, 8, 3)
    # Match 1: robot 0 is off from the start; its teammates 1..3 see it as mate slot 0.
    # trace[k] is after k + 1 cycles: the LED goes off after exactly T + 1 silent cycles.
    assert leds[1, :T, 1:4, 0].all()
    assert not leds[1, T:, 1:4, 0].any()
    # Every other link of match 1, and every link of match 0 (perfect channel), stays lit.
    assert leds[1, :, 1:4, 1:].all() and leds[1, :, 4:].all()
    assert leds[0].all()
    assert int(outcome["final"].stats.dead_link_ticks[0]) == 0


def test_dead_goalie_role_is_taken_over(sim, outcome):
    # Match 1's broadcast roles tick by tick through the first half (one more program:
    # the trace holds no roles). From two cycles after the dead link is flagged until
    # half time, exactly one of the goalie's teammates is the goalie. (After the second
    # half's kick-off robots 1 and 2 stand mirrored about the centre line and the goalie
    # slot's costs nearly tie, so the role can flicker between them for a tick.)
    state = jax.tree.map(lambda x: x[1], outcome["states"])
    params = jax.tree.map(lambda x: x[1], outcome["params"])
    step = jax.jit(sim.step)
    roles = []
    for _ in range(CFG_HALF_TICKS - 1):
        state = step(state, params)
        roles.append(np.asarray(state.pending.role))
    roles = np.stack(roles)  # (ticks, 8)
    goalies = (roles[T + 2:, 1:4] == tsdlib.GOALIE).sum(axis=1)
    np.testing.assert_array_equal(goalies, 1)
    assert (roles[:, 0] == tsdlib.GOALIE).all()  # the dead robot's last word, never updated
    final = np.asarray(outcome["final"].pending.role)
    assert (final[0, :4] == tsdlib.GOALIE).sum() == 1 and final[0, 0] == tsdlib.GOALIE


def test_match_is_deterministic_given_its_key(sim, run, outcome):
    final, trace = run(outcome["states"], outcome["params"])
    chex.assert_trees_all_equal(trace, outcome["trace"])
    chex.assert_trees_all_equal(final.stats, outcome["final"].stats)
    # Another key gives another match (same compiled program: no retrace).
    other = outcome["init"](jax.random.split(jax.random.key(99), NUM_MATCHES), outcome["params"])
    _, trace2 = run(other, outcome["params"])
    assert not np.array_equal(np.asarray(trace2.poses[0]), np.asarray(trace.poses[0]))


def test_matches_in_a_batch_differ_and_play_moves_robots(outcome):
    poses = np.asarray(outcome["trace"].poses)
    assert not np.array_equal(poses[0], poses[2])
    moved = np.linalg.norm(poses[0, -1, :, :2] - poses[0, 0, :, :2], axis=-1)
    assert (moved > 0.05).sum() >= 4
    # A switched-off robot never moves by itself (until the referee places it for the
    # second half): its heading stays, and its place changes only in a tick where another
    # robot overlaps it and the two are separated (the teammate taking over its goal).
    first_half = poses[1, : CFG_HALF_TICKS - 1]
    np.testing.assert_array_equal(first_half[:, 0, 2], poses[1, 0, 0, 2])
    moved = np.any(first_half[1:, 0, :2] != first_half[:-1, 0, :2], axis=-1)
    gap = np.linalg.norm(first_half[1:, 1:, :2] - first_half[1:, :1, :2], axis=-1).min(-1)
    assert np.all(gap[moved] < 2 * CFG.robot.radius + 1e-3), gap[moved]
    assert np.abs(first_half[:, 0, :2] - poses[1, 0, 0, :2]).max() < 0.01
