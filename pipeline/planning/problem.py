"""What a planner needs, behind small Protocols so planners and their tests do not import PyBullet."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, Sequence, runtime_checkable

import numpy as np

from mocap_io.transforms import wrap_to_pi

__all__ = ["RobotModel", "CollisionChecker", "PlanningProblem", "object_pose", "joint_delta", "unwrap_path"]


@runtime_checkable
class RobotModel(Protocol):
    """A serial arm in the world frame: ``fk(q) -> T_world_tool``, ``jacobian(q) -> (J (6, dof), T)`` with
    rows (v; w) of the tool origin in the world, ``joint_origins(q) -> (dof, 3)`` and joint limits."""

    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray

    def fk(self, q: np.ndarray) -> np.ndarray: ...

    def jacobian(self, q: np.ndarray, point_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]: ...

    def joint_origins(self, q: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class CollisionChecker(Protocol):
    """Is this arm configuration, with its held object, in collision? ``tol_m`` (optional): the contact
    depth tolerated, in metres. A checker that also offers ``clearance(q, max_m) -> float`` (the distance
    to the nearest obstacle, capped at ``max_m``) lets edge checks take long steps far from obstacles."""

    def in_collision(self, q: np.ndarray) -> bool: ...


@dataclass(frozen=True)
class PlanningProblem:
    """Start/goal configurations, the held object, the constraints, and the collision checker.

    ``constraints`` are world-frame TSRs on the object pose that must hold on the whole path (the pose
    constraint); ``guiding`` the ordered chain of guiding TSRs (world frame, None = free segment).
    ``object_radius_m`` bounds the distance of any object point from the object origin. ``ik`` and
    ``sample_goal`` let planners make new configurations (goal roots, configurations in a guiding TSR).
    Under the ``passage`` scope the pose constraint holds only on the guided legs, and
    ``outside_constraints`` on the others."""

    robot: RobotModel
    checker: CollisionChecker
    q_start: np.ndarray
    q_goals: Sequence[np.ndarray]
    T_tool_object: np.ndarray
    object_radius_m: float
    clearance_m: float
    constraints: tuple = ()
    guiding: tuple = ()
    constraint_tol: float = 1e-3
    guiding_poses: tuple = ()  # per guiding segment, its demonstrated object poses in the world (n, 4, 4)
    ik: Callable | None = None  # ik(T_world_tool, rng, q_seed) -> q (dof,) or None
    sample_goal: Callable | None = None  # sample_goal(rng) -> a new collision-free goal configuration or None
    requirement: Callable | None = None  # requirement(T_world_object) -> bool: the task's hard requirement
    name: str = "problem"  # names the problem in log lines (the task's name)
    # why no path can keep the pose constraint (a start or goal outside it), or "": a planner that keeps the
    # constraint fails at once with this reason; the others plan as usual
    pose_violation: str = ""
    # what holds outside the guided segments instead of ``constraints`` (the ``passage`` scope of
    # :mod:`pipeline.core.pose_scope`: the task's tilt limit, or nothing); None: ``constraints`` hold there too
    outside_constraints: tuple | None = None


def object_pose(problem: PlanningProblem, q: np.ndarray) -> np.ndarray:
    """``T_world_object`` at configuration q."""
    return problem.robot.fk(q) @ problem.T_tool_object


def joint_delta(robot, q_from: np.ndarray, q_to: np.ndarray) -> np.ndarray:
    """q_to - q_from with continuous joints taken the short way (within +-pi): configurations a whole turn
    of the wrist apart are the same arm pose."""
    d = np.asarray(q_to, dtype=float) - np.asarray(q_from, dtype=float)
    c = np.asarray(robot.continuous, dtype=bool)
    if np.any(c):
        d[..., c] = wrap_to_pi(d[..., c])
    return d


def unwrap_path(robot, path) -> np.ndarray:
    """The path with each configuration's continuous joints moved by whole turns next to its predecessor's
    (every edge then is the short motion that was checked)."""
    P = np.array(path, dtype=float)
    for k in range(1, len(P)):
        P[k] = P[k - 1] + joint_delta(robot, P[k - 1], P[k])
    return P
