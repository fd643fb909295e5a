"""A task is data: the robot's placement, the reference body and the moving object (convex pieces), the
demonstration to learn from, start and goal, the grasp, a camera. :mod:`tasks.task_file` reads one from a
``task.toml``; built-in and user tasks are the same thing.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from mocap_io.transforms import inv_pose
from pipeline.core.errors import InputError
from robots.robot_file import resolve_robot
from tasks.geometry import Body

__all__ = ["Task", "Camera", "Obstacle", "DemoSpec", "RobotPlacement", "with_demo_endpoints"]


@dataclass(frozen=True)
class Camera:
    """A look-at camera (world frame, metres, degrees)."""

    eye: tuple
    target: tuple
    up: tuple = (0.0, 0.0, 1.0)
    fov_deg: float = 45.0


@dataclass(frozen=True)
class Obstacle:
    """A static obstacle besides the reference body: ``body`` placed at ``T_world_body``."""

    name: str
    body: Body
    T_world_body: np.ndarray


@dataclass(frozen=True)
class RobotPlacement:
    """Which robot does the task and where: ``robot`` is a built-in robot's name or a robot file's path
    (:func:`robots.robot_file.resolve_robot`), ``name`` the robot file's name, ``T_world_base`` its base in
    the world, ``joints`` the held joints this task sets (the PR2's ``torso_lift_joint``)."""

    name: str
    T_world_base: np.ndarray
    joints: dict = field(default_factory=dict)
    robot: str = ""
    camera: "Camera | None" = None  # the overview for this robot (None: the task's)
    T_tool_object: np.ndarray | None = None  # this robot's own grasp (None: the task's)
    opening_m: float | None = None  # this robot's own gripper opening at that grasp (None: the task's)

    @property
    def robot_ref(self) -> str:
        return self.robot or self.name


@dataclass(frozen=True)
class DemoSpec:
    """The demonstration: a mocap file and the names of its rigid bodies. ``T_body_object`` is the moving
    object's frame in its rigid body's (the pivot offset), ``T_body_reference`` the reference body's frame in
    its rigid body's; identity when the pivots sit at the bodies' origins. ``hand_body`` names a third
    tracked body (with the tool frame at ``T_hand_tool`` in it) from which the grasp is measured."""

    path: Path
    moving_body: str
    reference_body: str
    T_body_object: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_body_reference: np.ndarray = field(default_factory=lambda: np.eye(4))
    hand_body: str | None = None
    T_hand_tool: np.ndarray = field(default_factory=lambda: np.eye(4))


@dataclass(frozen=True)
class Task:
    """Everything a run needs for one task.

    Poses: ``T_world_refbody`` places the reference body; ``T_refbody_ref`` is the reference frame on it (a
    stud, a compartment), in which the demonstration, start and goal are expressed; ``T_tool_object`` is the
    grasp (the object in the robot's tool frame). ``T_ref_start``/``T_ref_goal``/``T_tool_object`` are None
    until filled from the demonstration (see :func:`with_demo_endpoints`). ``learn_from`` is the task whose
    demonstration and learned constraints a transfer task uses.
    """

    name: str
    description: str
    robot: RobotPlacement  # the robot that does it (the task file's [robot], or one picked by for_robot)
    reference: Body
    moving: Body
    T_world_refbody: np.ndarray
    T_refbody_ref: np.ndarray
    T_ref_start: np.ndarray | None
    T_ref_goal: np.ndarray | None
    T_tool_object: np.ndarray | None
    gripper_opening_m: float
    camera: Camera
    close_camera: Camera
    demo: DemoSpec | None
    obstacles: tuple = ()
    tilt_limit_deg: float | None = None  # a check of the execution (the cup stays upright)
    pose_scope: str = "task"  # [learning] pose_constraint: where the pose constraint holds (pipeline.core.pose_scope)
    more_demos: tuple = ()  # [demo] more: further DemoSpecs, recorded like the first (a transfer task's: its source's too)
    release_at_goal: bool = False
    learn_from: Task | None = None
    source: Path | None = None  # the task file
    digest: str = ""  # of the task file, its geometry and its demonstration's source task
    decomposition: tuple = ()  # tasks.meshes.DecompositionReport of each body
    placements: tuple = ()  # RobotPlacement of every robot the task file places, the default first

    @property
    def T_world_base(self) -> np.ndarray:
        return self.robot.T_world_base

    @property
    def robot_names(self) -> tuple[str, ...]:
        """The robots this task places, the default first."""
        return tuple(p.name for p in self.placements) or (self.robot.name,)

    def for_robot_ref(self, ref: str | None) -> Task:
        """The task done by a robot given by name or robot file (``--robot``): a file's robot takes the
        placement of its name. Raises :class:`~pipeline.core.errors.InputError` (an unknown robot, a bad robot
        file, a robot the task does not place)."""
        if ref is None:
            return self
        spec = resolve_robot(ref)
        t = self.for_robot(spec.name)
        if str(ref) != spec.name:
            t = replace(t, robot=replace(t.robot, robot=str(spec.file)))
        return t

    def for_robot(self, name: str | None) -> Task:
        """The task done by robot ``name`` (a placement of the task file; None: the default robot).
        Raises :class:`~pipeline.core.errors.InputError` naming the task file and the robots it places."""
        if name is None or name == self.robot.name:
            return self
        for p in self.placements:
            if p.name == name:
                T = self.T_tool_object if p.T_tool_object is None else p.T_tool_object
                w = self.gripper_opening_m if p.opening_m is None else p.opening_m
                return replace(self, robot=p, camera=p.camera or self.camera, T_tool_object=T, gripper_opening_m=w)
        where = self.source or self.name
        raise InputError(f"{where}: no base pose for robot {name!r} (this task places: "
                         f"{', '.join(self.robot_names)}); add a [robots.{name}] table with its base, or let "
                         f"scripts/place_robot.py TASK --robot {name} --write search one")

    @property
    def T_world_ref(self) -> np.ndarray:
        return self.T_world_refbody @ self.T_refbody_ref

    @property
    def T_world_start(self) -> np.ndarray:
        return self.T_world_ref @ self._need(self.T_ref_start, "start")

    @property
    def T_world_goal(self) -> np.ndarray:
        return self.T_world_ref @ self._need(self.T_ref_goal, "goal")

    def _need(self, T, what: str) -> np.ndarray:
        if T is None:
            raise ValueError(f"task {self.name}: the {what} pose comes from the demonstration; call "
                             "with_demo_endpoints first")
        return T

    def tool_pose_for_object(self, T_world_obj: np.ndarray) -> np.ndarray:
        """``T_world_tool`` that holds the object at ``T_world_obj`` (works on (..., 4, 4))."""
        return T_world_obj @ inv_pose(self._need(self.T_tool_object, "grasp"))

    @property
    def learn_task(self) -> Task:
        """The task whose demonstration this one learns from (itself unless it is a transfer task)."""
        return self.learn_from if self.learn_from is not None else self

    @property
    def demos(self) -> tuple:
        """The DemoSpecs this task learns from: its source's first demonstration, then the further ones."""
        return (self.learn_task.demo,) + tuple(self.more_demos)

    @property
    def transfer_of(self) -> str | None:
        return self.learn_from.name if self.learn_from is not None else None

    @property
    def demo_task(self) -> str:
        return self.learn_task.name

    @property
    def is_paper_task(self) -> bool:
        return self.learn_from is None

    @property
    def mocap_moving_name(self) -> str:
        return self.learn_task.demo.moving_body

    @property
    def mocap_reference_name(self) -> str:
        return self.learn_task.demo.reference_body

    @property
    def complete(self) -> bool:
        """Start, goal and grasp are all known."""
        return all(T is not None for T in (self.T_ref_start, self.T_ref_goal, self.T_tool_object))


def with_demo_endpoints(task: Task, T_ref_obj: np.ndarray, T_tool_object: np.ndarray | None = None) -> Task:
    """``task`` with a missing start and goal taken from the demonstrated path ``T_ref_obj`` (N, 4, 4) (its
    first and last poses), and a missing grasp from ``T_tool_object`` (measured from the hand body)."""
    T_ref_obj = np.asarray(T_ref_obj, dtype=float)
    changes = {}
    if task.T_ref_start is None:
        changes["T_ref_start"] = T_ref_obj[0].copy()
    if task.T_ref_goal is None:
        changes["T_ref_goal"] = T_ref_obj[-1].copy()
    if task.T_tool_object is None and T_tool_object is not None:
        changes["T_tool_object"] = np.asarray(T_tool_object, dtype=float)
    return replace(task, **changes) if changes else task
