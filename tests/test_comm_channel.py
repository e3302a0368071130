"""Channel model (loss, bit errors, collisions, latency) against binomial bounds and
closed forms; link tracking against the TIMER_THRESHOLD rule with scripted teammates."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
from scipy import stats

from aibojax.comm import channel, link

N = 8


def _binomial_ok(successes, trials, p, alpha=1e-6):
    lo, hi = stats.binom.interval(1 - alpha, trials, p)
    return lo <= successes <= hi


def test_measured_loss_matches_configured_rate():
    params = channel.channel_params(loss_prob=0.2, bit_error_rate=2e-4, num_slots=1 << 30)
    keys = jax.random.split(jax.random.key(0), 3000)
    sending = jnp.ones(N, bool)
    got = jax.jit(jax.vmap(lambda k: channel.transmit(k, params, sending)))(keys)
    off_diag = ~np.eye(N, dtype=bool)
    trials = int(off_diag.sum()) * len(keys)
    lost = trials - int(np.asarray(got)[:, off_diag].sum())
    p = 1 - 0.8 * (1 - 2e-4) ** channel.MESSAGE_BITS
    np.testing.assert_allclose(float(channel.packet_error_prob(params)), p, rtol=1e-5)
    assert _binomial_ok(lost, trials, p), (lost / trials, p)
    assert not np.asarray(got)[:, ~off_diag].any()  # nobody hears itself


def test_collision_rate_matches_slotted_aloha():
    params = channel.channel_params(loss_prob=0.0, bit_error_rate=0.0, num_slots=16)
    sending = jnp.array([True] * 5 + [False] * 3)
    cycles = 4000
    slot_u = jax.random.uniform(jax.random.key(2), (cycles, 8))
    hit = np.asarray(jax.jit(jax.vmap(lambda u: channel.collided(u, params, sending)))(slot_u))
    assert not hit[:, 5:].any()  # silent robots never collide
    trials = 5 * cycles
    p = 1 - (15 / 16) ** 4  # another of the 4 other senders picked my slot
    assert _binomial_ok(int(hit[:, :5].sum()), trials, p)
    # A collided packet reaches no one.
    err_u = jax.random.uniform(jax.random.key(3), (cycles, 8, 8))
    got = np.asarray(jax.jit(jax.vmap(lambda u, e: channel.deliveries(u, e, params, sending)))(
        slot_u, err_u))
    np.testing.assert_array_equal(got[:, :5].any(axis=2), ~hit[:, :5])


def test_latency_delays_delivery_and_jits_once():
    params = channel.channel_params(loss_prob=0.0, bit_error_rate=0.0, num_slots=1 << 30,
                                    latency=2)
    template = {"x": jnp.zeros((N, 2))}
    state = channel.init_channel(params, template)

    @jax.jit
    @chex.assert_max_traces(n=1)
    def step(state, key, msg, sending):
        return channel.channel_step(state, params, msg, channel.transmit(key, params, sending))

    outs = []
    for c in range(5):
        msg = {"x": jnp.full((N, 2), float(c))}
        state, (m, d) = step(state, jax.random.key(c), msg, jnp.ones(N, bool))
        outs.append((float(m["x"][0, 0]), bool(d[0, 1])))
    assert outs[0] == (0.0, False) and outs[1] == (0.0, False)  # empty delay line
    assert outs[2:] == [(0.0, True), (1.0, True), (2.0, True)]


def _run_link(received_pattern, threshold=10, lead=2):
    state = link.init_links(1)
    dead, probes = [], []
    for r in received_pattern:
        state, probe = link.link_update(state, jnp.array([r]), threshold, lead)
        dead.append(bool(state.dead[0]))
        probes.append(bool(probe[0]))
    return np.array(dead), np.array(probes)


def test_dead_link_flagged_within_threshold_plus_one():
    threshold = 10
    for last in (0, 3, 17):
        pattern = [True] * (last + 1) + [False] * 40
        dead, probes = _run_link(pattern, threshold)
        first_dead = int(np.argmax(dead))
        assert dead.any() and first_dead - last <= threshold + 1
        assert not dead[:first_dead].any() and dead[first_dead:].all()
        assert probes.sum() == 1 and last < int(np.argmax(probes)) < first_dead
        assert link.status_leds(link.LinkState(jnp.zeros(1, jnp.int32), jnp.zeros(1, bool),
                                               jnp.array(dead[-1:])))[0] == (not dead[-1])


def test_live_link_answering_probes_is_never_flagged():
    """A teammate that speaks only every 50 cycles (longer than the threshold) but answers
    each EMERG_MSG stays alive; without the answers it would be flagged."""
    threshold, lead = 10, 2
    for answers in (True, False):
        state = link.init_links(1)
        probe_sent_at = None
        flagged = False
        for c in range(400):
            scheduled = c % 50 == 0
            answer = answers and probe_sent_at is not None and c == probe_sent_at + lead
            state, probe = link.link_update(state, jnp.array([scheduled or answer]),
                                            threshold, lead)
            if bool(probe[0]):
                probe_sent_at = c
            flagged |= bool(state.dead[0])
        assert flagged == (not answers)


def test_dead_link_recovers_on_a_message():
    dead, _ = _run_link([True] + [False] * 20 + [True, False])
    assert dead[20] and not dead[21] and not dead[22]
