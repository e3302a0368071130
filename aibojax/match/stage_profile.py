"""The physics match's camera frame, stage by stage (``aibojax.sim.stage_profile``): the
robots' stages and the radio's and the referee's."""

from __future__ import annotations

from collections.abc import Callable

import jax

from aibojax.match import physics as ph
from aibojax.sim.stage_profile import robot_stages


def match_stages(match: ph.PhysicsMatch, ms: ph.MatchState, params: ph.MatchParams
                 ) -> dict[str, tuple[Callable, tuple, int]]:
    """The stages of one frame of the physics matches ``ms`` (``physics.MatchState``,
    leading axis W) with ``params``: the robots' (``robot_stages``) and the radio's and
    referee's."""
    def game(m, p):
        return match.game(m.ref, p)

    def comm(m, p):
        on = match.robots_on(m.ref, p)
        heard = match.hear(m.comm, on)
        return match.broadcast(m.comm, heard, m.loop.agents.belief, m.loop.command,
                               game(m, p), m.ref, p, on, m.loop.key)

    def referee(m, p):
        return match.officiate(m.ref, m.loop, p)

    games = jax.jit(jax.vmap(game))(ms, params)
    return {**robot_stages(match.world, ms.loop, games),
            "comm": (comm, (ms, params), 1), "referee": (referee, (ms, params), 1),
            "frame": (match.step, (ms, params), 1)}
