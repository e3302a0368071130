"""The 4v4 localization diagnosis's misread count (``eval/diag_match_localization.py``):
percepts built exactly from the true pose fit the field, and a beacon, a goal post, a
line or a corner moved off its place counts as a misread, nothing else."""

import jax.numpy as jnp
from _scripts import load_script

from aibojax.field import beacon_positions
from aibojax.localization.observation import (
    empty_percepts,
    field_features,
    line_range_bearing,
    range_bearing,
)

diag = load_script("eval/diag_match_localization.py")


def test_misreads_count_only_what_does_not_fit_the_truth():
    features = field_features()
    pose = jnp.array([0.4, -0.3, 0.7])
    d_b, b_b = range_bearing(pose, beacon_positions()[:2])
    d_p, b_p = range_bearing(pose, jnp.array([2.7, 0.4]))
    d_l, b_l = line_range_bearing(pose, features.line_a[:2], features.line_b[:2])
    d_c, b_c = range_bearing(pose, features.corner_xy[:1])
    p = empty_percepts()
    exact = p.replace(
        lm_kind=p.lm_kind.at[:3].set(jnp.array([0, 1, 5])),
        lm_dist=p.lm_dist.at[:3].set(jnp.r_[d_b, d_p]),
        lm_bearing=p.lm_bearing.at[:3].set(jnp.r_[b_b, b_p]),
        lm_valid=p.lm_valid.at[:3].set(True),
        line_dist=p.line_dist.at[:2].set(d_l), line_bearing=p.line_bearing.at[:2].set(b_l),
        line_valid=p.line_valid.at[:2].set(True),
        corner_kind=p.corner_kind.at[0].set(features.corner_kind[0]),
        corner_dist=p.corner_dist.at[0].set(d_c[0]),
        corner_bearing=p.corner_bearing.at[0].set(b_c[0]),
        corner_valid=p.corner_valid.at[0].set(True))
    counts = {k: int(v) for k, v in diag.misreads(pose, exact, features).items()}
    assert counts == dict(beacons=2, posts=1, lines=2, corners=1, beacons_bad=0, posts_bad=0,
                          lines_bad=0, corners_bad=0), counts
    off = exact.replace(
        lm_bearing=exact.lm_bearing.at[1].add(0.5),  # the second beacon
        lm_dist=exact.lm_dist.at[2].multiply(2.0),  # the post
        line_bearing=exact.line_bearing.at[0].add(0.6),
        corner_dist=exact.corner_dist.at[0].multiply(1.8))
    counts = {k: int(v) for k, v in diag.misreads(pose, off, features).items()}
    assert (counts["beacons_bad"], counts["posts_bad"], counts["lines_bad"],
            counts["corners_bad"]) == (1, 1, 1, 1), counts
