"""One small exception hierarchy for the pipeline; each message says what to do about it."""
from __future__ import annotations

__all__ = ["PipelineError", "DemonstrationError", "LearningError", "ReachabilityError", "PlanningError",
           "RetimingError", "ExecutionError"]


class PipelineError(RuntimeError):
    """Base class of the pipeline's failures."""


class DemonstrationError(PipelineError):
    """The demonstration cannot be used (bodies missing, no overlap, too short)."""


class LearningError(PipelineError):
    """Constraint learning failed."""


class ReachabilityError(LearningError):
    """A learned guiding TSR's core is out of the robot's reach."""


class PlanningError(PipelineError):
    """The planning problem cannot be set up (no IK solution for the start or goal) or planning failed."""


class RetimingError(PipelineError):
    """Time-parametrization of a path failed or violated the limits."""


class ExecutionError(PipelineError):
    """Running the trajectory in physics failed."""
