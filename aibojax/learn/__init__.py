"""aibojax.learn: gait learning by finite-difference policy gradient, training checkpoints."""

from aibojax.learn.checkpoint import CheckpointError, TrainingCheckpoints, latest_step
from aibojax.learn.pg import (
    PGConfig,
    PGState,
    Proposal,
    average_over_worlds,
    estimate_adjustment,
    make_optimizer,
    normalize,
    pg_init,
    pg_iteration,
    pg_iterations,
    pg_propose,
    pg_run,
    pg_update,
    sample_perturbations,
)

__all__ = [
    "CheckpointError",
    "PGConfig",
    "PGState",
    "Proposal",
    "TrainingCheckpoints",
    "average_over_worlds",
    "estimate_adjustment",
    "latest_step",
    "make_optimizer",
    "normalize",
    "pg_init",
    "pg_iteration",
    "pg_iterations",
    "pg_propose",
    "pg_run",
    "pg_update",
    "sample_perturbations",
]
