"""Vision percepts -> landmark observations: what one camera frame tells localization.

``observations_from_vision(percepts)`` turns the vision pipeline's ``VisionPercepts``
(positions in the robot frame when the pipeline was given the camera pose in the robot
frame) into ``LandmarkObservations``: distances and bearings from the robot's origin.

- Landmarks: every found beacon (its kind by band order), then every fully visible
  goal post (kind: its goal; which post is not said). A post cut by the image border
  or hidden is left out: its floor point is not measured. The first
  ``MAX_LANDMARKS`` go into the slots.
- Lines: the floor segments with both ends below the horizon, longest (most pixels)
  first; each as the distance to its infinite line and the bearing of the foot of the
  perpendicular from the robot.
- Corners: the L and T corners of line pairs, with their orientation in the robot
  frame: the bisector of the L's two arms, or the T's stem (the segment that ends at
  the crossing), pointing away from the corner, as ``observation.field_features``
  defines it for the field's corners.

Pure, unbatched, jittable; ``jax.vmap`` batches frames. Non-finite numbers mark their
slot as not seen.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from aibojax.localization.observation import (
    MAX_CORNERS,
    MAX_LANDMARKS,
    MAX_LINES,
    sanitize_percepts,
)
from aibojax.types import LandmarkObservations, LinePercepts, VisionPercepts

# Landmark kinds of the beacons (field.BEACON_NAMES order) and each goal's two posts.
_BEACON_KINDS = np.arange(4, dtype=np.int32)
_POST_KINDS = np.array([4, 4, 5, 5], np.int32)


def _polar(xy: jax.Array) -> tuple[jax.Array, jax.Array]:
    return jnp.hypot(xy[..., 0], xy[..., 1]), jnp.arctan2(xy[..., 1], xy[..., 0])


def _line_feet(ends: jax.Array) -> jax.Array:
    """(S, 2) foot of the perpendicular from the origin to the lines through ends (S, 2, 2)."""
    a, d = ends[:, 0], ends[:, 1] - ends[:, 0]
    t = -jnp.sum(a * d, -1) / jnp.maximum(jnp.sum(d * d, -1), 1e-12)
    return a + t[:, None] * d


def _first_slots(valid: jax.Array, n: int, priority: jax.Array | None = None) -> jax.Array:
    """(n,) int32 indices of the first ``n`` entries of a stable sort that puts the valid
    entries (of ``valid`` (P,)) first, by descending ``priority`` (P,) int32 >= 0 when
    given, then the invalid ones, each group in index order.

    One top-k of unique scores (float32, exact below 2^24) instead of a sort of all P
    entries: on an accelerator one small kernel under vmap."""
    size = valid.shape[0]
    later = jnp.arange(size - 1, -1, -1, dtype=jnp.float32)  # earlier index, higher score
    first = later if priority is None else priority.astype(jnp.float32) * size + later
    return jax.lax.top_k(jnp.where(valid, first, later - size), n)[1]


def _arm(ends: jax.Array, corner: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Unit vector (2,) from a corner (2,) toward the end of the segment ``ends`` (2, 2)
    farther from it, and the distance () of its nearer end (whether the segment ends at
    the corner: a T's stem, or passes it)."""
    d = jnp.linalg.norm(ends - corner, axis=-1)
    v = ends[jnp.argmax(d)] - corner
    return v / jnp.maximum(jnp.linalg.norm(v), 1e-9), jnp.min(d)


def corner_orientations(lines: LinePercepts, pairs: jax.Array | None = None) -> jax.Array:
    """Robot-frame direction of line pairs' corners: the L's bisector or the T's stem,
    away from the corner (radians; meaningful where ``corner_valid``). ``pairs``: indices
    into the P pairs to orient (default all): (len(pairs),)."""
    i, j = np.triu_indices(lines.valid.shape[0], 1)
    pairs = jnp.arange(i.shape[0]) if pairs is None else pairs
    i, j = jnp.asarray(i)[pairs], jnp.asarray(j)[pairs]
    p = lines.corner[pairs]
    arm_i, near_i = jax.vmap(_arm)(lines.ground_ends[i], p)
    arm_j, near_j = jax.vmap(_arm)(lines.ground_ends[j], p)
    stem = jnp.where((near_i <= near_j)[:, None], arm_i, arm_j)
    v = jnp.where((lines.corner_kind[pairs] == 0)[:, None], arm_i + arm_j, stem)
    return jnp.arctan2(v[:, 1], v[:, 0])


# A floor segment with both ends this near the centre circle's stripe (metres beyond its
# radius, at the pose estimate) is taken for one of its arcs; a corner this near the
# centre for one that arcs make (the field has no L or T corner within 1 m of it).
CIRCLE_MARGIN = 0.12
CIRCLE_CORNER_CLEARANCE = 0.4


def drop_centre_circle(lines: LinePercepts, pose: jax.Array, radius: float,
                       trusted: jax.Array) -> LinePercepts:
    """``lines`` without the segments and corners that lie on the centre circle of
    ``radius`` m as seen from the pose estimate ``pose`` (3,) (field frame), where
    ``trusted`` () bool (a robot that is lost keeps them all).

    Line detection fits straight segments, and a robot facing the centre circle from
    0.6-0.8 m (the kick-off places) finds two of its arcs, 0.4-0.6 m chords at 40-70
    degrees to every field line, and an L corner where they meet; taken for field lines
    they turned the heading estimate by up to 50 degrees within a second of a kick-off.
    """
    c, s = jnp.cos(pose[2]), jnp.sin(pose[2])
    rot = jnp.array([[c, -s], [s, c]])

    def from_centre(xy):
        return jnp.linalg.norm(xy @ rot.T + pose[:2], axis=-1)

    arc = trusted & jnp.all(from_centre(lines.ground_ends) <= radius + CIRCLE_MARGIN, axis=-1)
    i, j = np.triu_indices(lines.valid.shape[0], 1)
    near = trusted & (from_centre(lines.corner) <= radius + CIRCLE_CORNER_CLEARANCE)
    return lines.replace(valid=lines.valid & ~arc,
                         corner_valid=lines.corner_valid & ~arc[i] & ~arc[j] & ~near)


def observations_from_vision(percepts: VisionPercepts) -> LandmarkObservations:
    """``LandmarkObservations`` of one frame's ``VisionPercepts`` (module docstring).

    Only the slots kept are measured: the lines' feet and the corners' orientations of
    the first ``MAX_LINES`` and ``MAX_CORNERS``, not of every line and line pair."""
    lm = percepts.landmarks
    xy = jnp.concatenate([lm.beacons, lm.posts.reshape(4, 2)])
    valid = jnp.concatenate(
        [lm.beacons_found, (lm.post_visible & lm.goals_found[:, None]).reshape(4)]
    )
    kinds = jnp.asarray(np.concatenate([_BEACON_KINDS, _POST_KINDS]))
    keep = _first_slots(valid, MAX_LANDMARKS)
    lm_dist, lm_bearing = _polar(xy[keep])

    ln = percepts.lines
    line_ok = ln.valid & ln.ground_ok
    # Longest (most pixels) first.
    keep_lines = _first_slots(line_ok, MAX_LINES, ln.count)
    line_dist, line_bearing = _polar(_line_feet(ln.ground_ends[keep_lines]))

    keep_corners = _first_slots(ln.corner_valid, MAX_CORNERS)
    c_dist, c_bearing = _polar(ln.corner[keep_corners])
    return sanitize_percepts(
        LandmarkObservations(
            lm_kind=kinds[keep],
            lm_dist=lm_dist,
            lm_bearing=lm_bearing,
            lm_valid=valid[keep],
            line_dist=line_dist,
            line_bearing=line_bearing,
            line_valid=line_ok[keep_lines],
            corner_kind=ln.corner_kind[keep_corners],
            corner_dist=c_dist,
            corner_bearing=c_bearing,
            corner_orient=corner_orientations(ln, keep_corners),
            corner_valid=ln.corner_valid[keep_corners],
        )
    )
