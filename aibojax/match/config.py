"""Configuration of the batched 4v4 match simulator and of the strategy evaluation.

Loaded with ``aibojax.config.load_config(MatchJobConfig, "configs/match.yaml", overrides)``;
every range is checked on load with an error naming the key. SI units throughout.
"""

from __future__ import annotations

import dataclasses
from dataclasses import field

from aibojax.config import ConfigError, checked, in_range, non_negative, one_of, positive
from aibojax.io.common import TableError
from aibojax.robot import constants as C
from aibojax.strategy.player import PLAYS

STRATEGY_KINDS = ("fuzzy_tsd", "all_attack", "all_defence", "random")


@dataclasses.dataclass(frozen=True)
@checked
class RobotConfig:
    """Abstract robots: 2-D discs with walk-speed limits (an ellipse: forward or backward
    along x, sideways along y) and multiplicative plus additive motion noise."""

    forward_speed: float = field(default=0.30, metadata=positive())  # m/s
    backward_speed: float = field(default=0.20, metadata=positive())  # m/s
    side_speed: float = field(default=0.20, metadata=positive())  # m/s
    turn_rate: float = field(default=2.0, metadata=positive())  # rad/s
    walk_table: str | None = None  # walk_table.json; its measured speeds replace the above
    dribble_factor: float = field(default=0.7, metadata=in_range(0.0, 1.0))
    radius: float = field(default=0.12, metadata=positive())  # m, collision disc
    noise_rel: float = field(default=0.1, metadata=non_negative())  # fraction of velocity
    noise_abs: float = field(default=0.02, metadata=non_negative())  # m/s
    turn_noise: float = field(default=0.1, metadata=non_negative())  # rad/s
    # Walking and turning share one budget (|v| / v_max + |omega| / turn_rate <= 1), as
    # the physics walk does (measured: aibojax.match.calibration sets it).
    shared_turn_budget: bool = False
    # The walk's start-up: its velocity follows the command with these first-order time
    # constants (s; 0: at once), walking and turning (measured: the calibration sets them).
    startup_walk_s: float = field(default=0.0, metadata=non_negative())
    startup_turn_s: float = field(default=0.0, metadata=non_negative())

    def __post_init__(self):
        if self.walk_table is not None:
            from aibojax.io.walk_table import load_walk_table

            try:
                load_walk_table(self.walk_table)
            except (TableError, OSError) as e:
                raise ConfigError(str(e), "walk_table", self.walk_table) from None


@dataclasses.dataclass(frozen=True)
@checked
class BallConfig:
    decel: float = field(default=0.6, metadata=positive())  # m/s^2 rolling friction
    restitution: float = field(default=0.6, metadata=in_range(0.0, 1.0))  # walls, posts
    robot_restitution: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    post_radius: float = field(default=0.025, metadata=positive())  # m
    substeps: int = field(default=4, metadata=positive())  # per control tick
    kick_speed_noise: float = field(default=0.1, metadata=non_negative())  # fraction
    kick_angle_noise: float = field(default=0.08, metadata=non_negative())  # rad


@dataclasses.dataclass(frozen=True)
@checked
class PerceptionConfig:
    """Camera field of view (the ERS-7's, ``aibojax.robot.constants``) about the head pan;
    range-proportional noise."""

    fov_deg: float = field(default=C.CAMERA_FOVX_DEG, metadata=in_range(1.0, 180.0))
    ball_range: float = field(default=3.5, metadata=positive())  # m
    robot_range: float = field(default=3.0, metadata=positive())  # m
    landmark_range: float = field(default=7.0, metadata=positive())  # m
    detect_prob: float = field(default=0.9, metadata=in_range(0.0, 1.0))
    range_noise: float = field(default=0.08, metadata=non_negative())  # fraction of range
    bearing_noise_deg: float = field(default=3.0, metadata=non_negative())


@dataclasses.dataclass(frozen=True)
@checked
class LocalizationConfig:
    """Stand-in localization: the true pose plus a slowly varying (AR(1)) error."""

    position_sigma: float = field(default=0.08, metadata=non_negative())  # m
    angle_sigma: float = field(default=0.06, metadata=non_negative())  # rad
    correlation: float = field(default=0.95, metadata=in_range(0.0, 1.0))  # per tick
    reliability: float = field(default=0.8, metadata=in_range(0.0, 1.0))


@dataclasses.dataclass(frozen=True)
@checked
class CommConfig:
    loss_prob: float = field(default=0.1, metadata=in_range(0.0, 1.0))
    bit_error_rate: float = field(default=1e-5, metadata=in_range(0.0, 1.0))
    num_slots: int = field(default=32, metadata=positive())  # collision slots per cycle
    latency: int = field(default=0, metadata=non_negative())  # extra cycles of delay
    send_period: int = field(default=3, metadata=positive())  # cycles between messages
    timer_threshold: int = field(default=10, metadata=positive())  # TIMER_THRESHOLD, cycles


@dataclasses.dataclass(frozen=True)
@checked
class MatchConfig:
    """One match: control/decision tick ``dt`` (10 Hz), two halves of ``half_duration``.

    calibration: the physics-measured table (``aibojax.match.calibration``) whose walk
    limits, turn rate, ball deceleration and kicks replace ``robot``'s speeds, ``ball``'s
    ``decel`` and the kick table: "default" (the shipped
    ``assets/match_calibration.json``), a path, or null to use this config's numbers.

    play: what the robot going for the ball does, for every strategy
    (``strategy.player.with_play``): "kick" (default) walks behind the ball and kicks it
    at the goal from the kick's spot (``behaviors.approach_kick``); "dribble" takes it
    under the chin and walks it in, shooting within the strategy's range. Physics plays
    "kick" (its walk with the ball under the chin covers about 0.1 m/s and walks over the
    ball), and so does this engine by default, as it is calibrated to mimic physics; a
    physics round robin hands the abstract engine this same play for ``--compare``."""

    dt: float = field(default=0.1, metadata=positive())  # s, decision and control tick
    half_duration: float = field(default=600.0, metadata=positive())  # s
    ball_forget: float = field(default=10.0, metadata=positive())  # s, report section 7.4
    robot: RobotConfig = RobotConfig()
    ball: BallConfig = BallConfig()
    perception: PerceptionConfig = PerceptionConfig()
    localization: LocalizationConfig = LocalizationConfig()
    comm: CommConfig = CommConfig()
    calibration: str | None = "default"
    play: str = field(default="kick", metadata=one_of(*PLAYS))

    def __post_init__(self):
        if self.calibration is not None:
            from aibojax.match import calibration

            try:
                calibration.load(calibration.resolve(self.calibration))
            except (TableError, OSError) as e:
                raise ConfigError(str(e), "calibration", self.calibration) from None
        lead = probe_lead(self.comm)
        if self.comm.timer_threshold <= lead:
            raise ConfigError(f"must exceed the probe round trip of {lead} cycles "
                              "(2 * (1 + latency))", "comm.timer_threshold",
                              self.comm.timer_threshold)
        if self.comm.send_period >= self.comm.timer_threshold:
            raise ConfigError(f"must be below timer_threshold ({self.comm.timer_threshold})",
                              "comm.send_period", self.comm.send_period)


def probe_lead(comm: CommConfig) -> int:
    """Cycles for an EMERG_MSG and its answer: one send delay each way plus latency."""
    return 2 * (1 + comm.latency)


@dataclasses.dataclass(frozen=True)
@checked
class EvalConfig:
    strategies: tuple[str, ...] = ("fuzzy_tsd", "all_attack", "all_defence", "random")
    # Two at least: a pairing's spread of goal differences (the power analysis) needs two.
    matches_per_pairing: int = field(default=8, metadata=in_range(2, 1_000_000))
    batch_size: int = field(default=64, metadata=positive())  # matches per jitted call
    heatmap_every: int = field(default=10, metadata=positive())  # ticks between samples
    replay_seconds: float = field(default=60.0, metadata=positive())
    replay_format: str = field(default="gif", metadata=one_of("gif", "mp4"))
    seed: int = 0
    out: str = "out/match"

    def __post_init__(self):
        for i, s in enumerate(self.strategies):
            if s not in STRATEGY_KINDS:
                raise ConfigError(f"must be one of {list(STRATEGY_KINDS)}", f"strategies[{i}]",
                                  s)
        if len(set(self.strategies)) < 2:
            raise ConfigError("need at least two different strategies", "strategies",
                              list(self.strategies))


@dataclasses.dataclass(frozen=True)
@checked
class MatchJobConfig:
    match: MatchConfig = MatchConfig()
    eval: EvalConfig = EvalConfig()
