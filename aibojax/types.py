"""The contracts between the stages of one robot's tick, as typed pytrees.

One robot's tick (Impossibles 2007 report, chapter 2, Figure 2-1):

    camera frame --vision--> VisionPercepts --from_vision--> LandmarkObservations
      --Localizer--> pose --> BeliefInput --belief--> WorldModel
      --Player.decide--> Command --motion--> joint targets --> physics

Every type is an unbatched ``flax.struct`` dataclass of fixed shapes (a leading batch
axis appears under ``jax.vmap``); invalid slots are masked by their ``*_valid`` /
``*_found`` flags and ignored whatever they hold. Frames: the robot frame has x
forward, y left, origin on the ground under the neck; the field frame is that of
``aibojax.field``. Units: metres, radians, seconds.

Only data lives here, and the two protocols (``Localizer``, ``Player``) as named tuples
of pure functions; the stages themselves live in their packages.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
from flax import struct

# --- vision -> (vision pipeline output) ---------------------------------------------


@struct.dataclass
class BallPercept:
    """found: () bool; position: (3,) metres in the camera pose's base frame; centre: (2,)
    image coordinates (pixels); radius: () pixels; range_from_size: () metres from the
    camera, by the apparent radius."""

    found: jax.Array
    position: jax.Array
    centre: jax.Array
    radius: jax.Array
    range_from_size: jax.Array


@struct.dataclass
class LandmarkPercepts:
    """Goals (yellow, sky-blue) and beacons (``field.BEACON_NAMES`` order); metres.

    goals_found (2,) bool; posts (2, 2, 2) floor points of each goal's left and right
    post as the image shows them (left: smaller image column); post_visible (2, 2) bool,
    the post is fully visible (not cut by the image border nor hidden, so its point is
    measured, not guessed); goals (2, 2) the midpoint of the two posts. beacons_found
    (4,) bool, beacons (4, 2) centres (found only when the two top bands are whole).
    """

    goals_found: jax.Array
    goals: jax.Array
    posts: jax.Array
    post_visible: jax.Array
    beacons_found: jax.Array
    beacons: jax.Array


@struct.dataclass
class ObstaclePercepts:
    """valid (M,) bool; left, right (M, 2) floor points of the front edge, metres;
    team (M,) int32 0 red, 1 dark blue."""

    valid: jax.Array
    left: jax.Array
    right: jax.Array
    team: jax.Array


@struct.dataclass
class LinePercepts:
    """S line slots. valid: (S,) bool; count: (S,) int32 pixels; image_ends: (S, 2, 2)
    full-size image end points; ground_ends: (S, 2, 2) floor end points, metres;
    ground_ok: (S,) bool, both ends below the horizon. Corners over line pairs
    (P = S (S - 1) / 2): corner_valid (P,), corner (P, 2) metres, corner_kind (P,) int32
    0 = L, 1 = T."""

    valid: jax.Array
    count: jax.Array
    image_ends: jax.Array
    ground_ends: jax.Array
    ground_ok: jax.Array
    corner_valid: jax.Array
    corner: jax.Array
    corner_kind: jax.Array


@struct.dataclass
class VisionPercepts:
    """Everything one camera frame shows (``aibojax.vision.pipeline.perceive``).

    Positions are in the frame of the camera pose the pipeline was given (the robot
    frame when that pose is the camera in the robot frame). ``labels_converged``: () bool,
    blob labelling finished within its round budget.
    """

    ball: BallPercept
    landmarks: LandmarkPercepts
    obstacles: ObstaclePercepts
    lines: LinePercepts
    labels_converged: jax.Array


# --- -> localization ------------------------------------------------------------------


@struct.dataclass
class LandmarkObservations:
    """What localization consumes from one frame, robot frame.

    Landmarks (beacons and goal posts, ``aibojax.localization.observation`` kinds in
    [0, 6)): lm_kind (L,) int32; lm_dist (L,) m; lm_bearing (L,) rad; lm_valid (L,) bool.
    Field lines, as the foot of the perpendicular from the robot: line_dist (N,) m;
    line_bearing (N,) rad; line_valid (N,) bool. L/T corners: corner_kind (K,) int32
    0 = L, 1 = T; corner_dist (K,) m; corner_bearing (K,) rad; corner_orient (K,) rad,
    the direction of the corner's bisector (L) or stem (T) in the robot frame;
    corner_valid (K,) bool. Sizes: L = 4, N = 3, K = 2.
    """

    lm_kind: jax.Array
    lm_dist: jax.Array
    lm_bearing: jax.Array
    lm_valid: jax.Array
    line_dist: jax.Array
    line_bearing: jax.Array
    line_valid: jax.Array
    corner_kind: jax.Array
    corner_dist: jax.Array
    corner_bearing: jax.Array
    corner_orient: jax.Array
    corner_valid: jax.Array


class Localizer(NamedTuple):
    """A localization method's pure functions with its static sizes bound
    (``aibojax.localization.make_localizer``).

    ``init(key, params, pose=None) -> state``; ``motion_update(state, odometry (3,), key)
    -> state``; ``sensor_update(state, LandmarkObservations, key) -> state``;
    ``estimate(state) -> (pose (3,), uncertainty (3,))`` in m, m, rad.
    """

    name: str
    init: Callable[..., Any]
    motion_update: Callable[..., Any]
    sensor_update: Callable[..., Any]
    estimate: Callable[..., Any]
    memory_bytes: int  # belief bytes per robot
    features: Any  # aibojax.localization.observation.FieldFeatures


# --- -> belief --------------------------------------------------------------------------


@struct.dataclass
class BeliefInput:
    """One robot's sensing for a cycle, what the world model integrates.

    time: () float32 s. pose: (3,) float32 field-frame (x, y, theta) from localization;
    pose_reliability: () float32 in [0, 1]. rel: (S, 2) float32 robot-frame positions
    of the ``aibojax.belief.model`` slots (S = 14); seen: (S,) bool; reliability: (S,)
    float32 of each percept. odometry: (3,) float32 (dx m, dy m, dtheta rad), the robot's
    own motion since the last cycle in the robot frame of that cycle, or None where the
    robot has none (then the world model takes the change of ``pose``).
    """

    time: jax.Array
    pose: jax.Array
    pose_reliability: jax.Array
    rel: jax.Array
    seen: jax.Array
    reliability: jax.Array
    odometry: jax.Array | None = None


# --- -> decision -> motion ------------------------------------------------------------


@struct.dataclass
class GameInfo:
    """The game as one robot knows it (from the game controller).

    time: () float32 s since kick-off of the first half. own_score, opp_score: () int32.
    attack_sign: () float32, +1 when the team attacks +x (the sky-blue goal) this half.
    player_index: () int32, 0..3 in the team (0 starts as goalie).
    seed: () uint32, the team's random seed for the match (random strategies).
    """

    time: jax.Array
    own_score: jax.Array
    opp_score: jax.Array
    attack_sign: jax.Array
    player_index: jax.Array
    seed: jax.Array


@struct.dataclass
class Command:
    """One robot's decision for a cycle, what behaviours emit to motion (scalars).

    The report's walk command (Impossibles 2007 report, section 7.4, "Walking"): turn,
    direction, speed and ball ownership, plus a look target; and its shoot command.
    direction: () float32 rad, direction of travel in the robot frame.
    speed: () float32 in [0, 1], a fraction of the walk's top speed in that direction.
    turn: () float32 in [-1, 1], rotation as a fraction of the top turn rate, + = left.
    owns_ball: () bool, keep the ball under the chin while walking.
    head_pan: () float32 rad, head pan target (+ = left), the camera's direction.
    kick: () int32, index into ``aibojax.strategy.behaviors.KICKS`` or ``NO_KICK`` (-1);
    a kick is a blocking skill. kick_angle: () float32 rad, the chosen kick's angle.
    role: () int32 (``tsd.GOALIE``/``DEFENDER``/``ATTACKER``); looking: () bool.
    """

    direction: jax.Array
    speed: jax.Array
    turn: jax.Array
    owns_ball: jax.Array
    head_pan: jax.Array
    kick: jax.Array
    kick_angle: jax.Array
    role: jax.Array
    looking: jax.Array


class Player(NamedTuple):
    """A strategy (the report's AbstractPlayer, Figure 2-2) as three pure functions and
    an initializer; see ``aibojax.strategy.player``.

    ``init() -> WorldModel``; ``sense(WorldModel, BeliefInput, Inbox) -> WorldModel``;
    ``decide(params, WorldModel, GameInfo) -> Command``;
    ``tell(WorldModel, Command, GameInfo) -> Message``.
    """

    init: Callable[[], Any]
    sense: Callable[[Any, BeliefInput, Any], Any]
    decide: Callable[[Any, Any, GameInfo], Command]
    tell: Callable[[Any, Command, GameInfo], Any]
