"""The project's one exception hierarchy; each message says what to do about it.

This module imports nothing, so every layer above :mod:`mocap_io` (``robots``, ``tasks`` and the stages)
raises from it without importing anything above itself. :mod:`mocap_io` stands alone below it: its one
error, ``mocap_io.MocapFormatError``, is a plain ``ValueError``, and the pipeline re-raises it as a
:class:`TakeFileError` (the same message, the original as ``__cause__``)::

    PipelineError
    ├── InputError            bad input: a file, a key, a parameter (the command-line tools exit 2)
    │   ├── TakeFileError     a demonstration file mocap_io cannot read
    │   ├── RobotFileError    a robot file (robots/*.toml) cannot be used
    │   ├── TaskFileError     a task file (task.toml) cannot be used
    │   └── MeshFileError     a mesh or URDF file cannot be used
    ├── ModelError            a robot or scene model cannot be loaded or built
    ├── DemonstrationError    the demonstration cannot be used (bodies missing, no overlap, too short)
    ├── LearningError         constraint learning failed
    │   └── ReachabilityError a guiding TSR's core is out of the robot's reach
    ├── PlanningError         no start or goal configuration, or no path
    │   └── IKError           inverse kinematics found no solution
    ├── RetimingError         time-parametrization failed or violated the limits
    ├── ExecutionError        running the trajectory in physics failed
    └── StageError            a stage of a run failed (``stage``, ``reason``)
"""
from __future__ import annotations

__all__ = ["PipelineError", "InputError", "TakeFileError", "RobotFileError", "TaskFileError", "MeshFileError", "ModelError", "DemonstrationError", "LearningError",
           "ReachabilityError", "PlanningError", "IKError", "RetimingError", "ExecutionError", "StageError"]


class PipelineError(RuntimeError):
    """Base class of the project's failures."""


class InputError(PipelineError, ValueError):
    """A file, key or parameter the user gave cannot be used."""


class TakeFileError(InputError):
    """A demonstration file that :mod:`mocap_io` cannot read (its ``MocapFormatError`` is the cause)."""


class RobotFileError(InputError):
    """A robot file cannot be used: a missing or unknown key, a link or joint the URDF does not have."""


class TaskFileError(InputError):
    """A task file cannot be used: a missing or unknown key, a wrong type, a missing or empty mesh."""


class MeshFileError(InputError):
    """A mesh or URDF file cannot be used (missing, unreadable, no volume)."""


class ModelError(PipelineError):
    """A robot or scene model cannot be loaded or built (a missing package or mesh)."""


class DemonstrationError(PipelineError):
    """The demonstration cannot be used (bodies missing, no overlap, too short)."""


class LearningError(PipelineError):
    """Constraint learning failed."""


class ReachabilityError(LearningError):
    """A learned guiding TSR's core is out of the robot's reach."""


class PlanningError(PipelineError):
    """The planning problem cannot be set up (no IK solution for the start or goal) or planning failed."""


class IKError(PlanningError):
    """IK found no solution; the message says how far the best attempt was."""


class RetimingError(PipelineError):
    """Time-parametrization of a path failed or violated the limits."""


class ExecutionError(PipelineError):
    """Running the trajectory in physics failed."""


class StageError(PipelineError):
    """A stage of a run failed; ``stage`` names it and ``reason`` says why."""

    def __init__(self, stage: str, reason: str):
        super().__init__(f"stage {stage} failed: {reason}")
        self.stage, self.reason = str(stage), reason

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.stage, self.reason))
