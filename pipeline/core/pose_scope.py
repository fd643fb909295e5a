"""Where the learned pose constraint holds: the choice ``[learning] pose_constraint`` of a task file and
``--pose-constraint`` of ``run_task.py``, ``plan.py`` and ``benchmark.py``.

Li & Berenson (ISRR 2016, Section 6) name the pose constraint's weakness: from one demonstration it "may
easily detect pose constraints in cases that do not have such constraints" (the wheel's turn about its
axle). The scope lets a user keep the constraint where the geometry needs it:

- ``task`` (the paper's default): on the whole path;
- ``passage``: in the guided segments and where the object enters them (the leg into a passage ends on a
  pose that keeps it); outside, the orientation is free;
- ``off``: nowhere; the guiding TSRs still bound the orientation inside the passage.

A task's own orientation requirement (``[task] tilt_limit_deg``: the cup stays upright) is real and stays:
where the learned constraint does not hold, :func:`tilt_tsr` keeps the object within it.
"""
from __future__ import annotations

from enum import StrEnum

import numpy as np

from pipeline.core.tsr import TSR

__all__ = ["PoseScope", "POSE_SCOPES", "POSE_SCOPE_HELP", "as_pose_scope", "tilt_tsr"]


class PoseScope(StrEnum):
    """Where the learned pose constraint holds (module docstring)."""

    TASK = "task"
    PASSAGE = "passage"
    OFF = "off"


POSE_SCOPES = tuple(s.value for s in PoseScope)
#: the ``--pose-constraint`` option's help, the same in every command
POSE_SCOPE_HELP = ("where the learned pose constraint holds: task (the whole path, the paper's), passage (only in "
                   "the guided segments and where the object enters them) or off; default: the task file's "
                   "[learning] pose_constraint, else task")


def as_pose_scope(value, where: str = "pose_constraint") -> PoseScope:
    """``value`` as a :class:`PoseScope`; a ValueError naming ``where`` and the choices otherwise."""
    try:
        return PoseScope(value)
    except ValueError:
        raise ValueError(f"{where}: {value!r} is not one of {', '.join(POSE_SCOPES)}") from None


#: how far inside the cone the tilt box stays (rad): twice the planner's constraint tolerance (1e-3), so
#: that a path kept to the box within that tolerance still keeps the limit
TILT_MARGIN_RAD = 2e-3


def tilt_tsr(limit_deg: float, margin_rad: float = TILT_MARGIN_RAD) -> TSR:
    """A world-frame orientation TSR inside the cone of ``limit_deg`` about the world's z axis: roll and
    pitch within +-a, yaw and translation free. With ``R = Rz Ry Rx``, the object's z axis makes an angle
    theta with the world's where ``cos(theta) = cos(roll) cos(pitch)``, so the box's corners reach the cone
    when ``cos(a)^2 = cos(limit)`` (a 10 deg cone gives a = 7.07 deg); ``margin_rad`` less than that, every
    pose in the box keeps the requirement with room for the planner's tolerance."""
    if not 0.0 < limit_deg < 90.0:
        raise ValueError(f"tilt_limit_deg: {limit_deg} is outside (0, 90) degrees")
    a = float(np.arccos(np.sqrt(np.cos(np.radians(limit_deg))))) - margin_rad
    if a <= 0:
        raise ValueError(f"tilt_limit_deg: {limit_deg} deg leaves no room inside a {margin_rad} rad margin")
    B = np.array([[-np.inf, np.inf]] * 6)
    B[3] = B[4] = [-a, a]
    return TSR(np.eye(4), np.eye(4), B)
