"""A task is data: scene placement, start and goal of the moving object, the grasp, a camera."""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from mocap_io.transforms import inv_pose

__all__ = ["Task", "ObjectKind", "ReferenceKind", "Camera", "BoxObstacle", "PassageExit"]


class ObjectKind(StrEnum):
    """The built-in moving objects (their geometry is in :mod:`tasks.objects`)."""

    LUG_NUT = "lug_nut"
    WHEEL = "wheel"
    CUP = "cup"


class ReferenceKind(StrEnum):
    """The built-in reference bodies."""

    HUB = "hub"
    SHELF = "shelf"


@dataclass(frozen=True)
class Camera:
    """A look-at camera (world frame, metres, degrees)."""

    eye: tuple
    target: tuple
    up: tuple = (0.0, 0.0, 1.0)
    fov_deg: float = 45.0


@dataclass(frozen=True)
class BoxObstacle:
    """An added obstacle (transfer tasks): a box at ``T_world_box`` with half extents in metres."""

    name: str
    T_world_box: np.ndarray
    half_extents_m: tuple
    rgba: tuple = (0.75, 0.2, 0.2, 1.0)


@dataclass(frozen=True)
class PassageExit:
    """Where the object becomes free: coordinate ``axis`` (0=x, 1=y, 2=z) of the object's origin in the
    reference frame crosses ``value_m``; ``free_side`` is +1 if free above the value, -1 if below."""

    axis: int
    value_m: float
    free_side: int = 1

    def is_free(self, T_ref_obj: np.ndarray) -> np.ndarray:
        return self.free_side * (np.asarray(T_ref_obj)[..., self.axis, 3] - self.value_m) > 0


@dataclass(frozen=True)
class Task:
    """Everything a script needs to build and run one task.

    Poses: ``T_world_refbody`` places the reference body (hub or shelf); ``T_refbody_ref`` is the
    reference frame on it (a stud, a compartment); start/goal are the moving object's poses in the
    reference frame; ``T_tool_object`` is the grasp (object in the PR2's ``r_gripper_tool_frame``).
    """

    name: str
    description: str
    demo_task: str  # the paper task whose demonstration this task learns from
    moving: ObjectKind
    reference: ReferenceKind
    T_world_refbody: np.ndarray
    T_refbody_ref: np.ndarray
    T_ref_start: np.ndarray
    T_ref_goal: np.ndarray
    T_world_base: np.ndarray
    torso_height_m: float
    T_tool_object: np.ndarray
    gripper_opening_m: float
    camera: Camera
    close_camera: Camera
    passage: PassageExit
    tightest_clearance_m: float
    reference_height_m: float  # hub axis / shelf bottom above the floor (for the stand/cabinet)
    obstacles: tuple = ()
    tilt_limit_deg: float | None = None  # hard requirement (the cup stays upright)
    release_at_goal: bool = False
    mocap_moving_name: str = ""
    mocap_reference_name: str = ""
    transfer_of: str | None = None
    extra: dict = field(default_factory=dict)

    @property
    def T_world_ref(self) -> np.ndarray:
        return self.T_world_refbody @ self.T_refbody_ref

    @property
    def T_world_start(self) -> np.ndarray:
        return self.T_world_ref @ self.T_ref_start

    @property
    def T_world_goal(self) -> np.ndarray:
        return self.T_world_ref @ self.T_ref_goal

    def tool_pose_for_object(self, T_world_obj: np.ndarray) -> np.ndarray:
        """``T_world_tool`` that holds the object at ``T_world_obj`` (works on (..., 4, 4))."""
        return T_world_obj @ inv_pose(self.T_tool_object)

    @property
    def is_paper_task(self) -> bool:
        return self.transfer_of is None
