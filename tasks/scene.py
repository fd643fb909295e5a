"""Build a task's scene in an explicit PyBullet client (with or without its robot)."""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from pipeline.core.bullet import closest_distance, pb
from mocap_io.transforms import pq_from_pose
from robots.collision import PyBulletArmChecker
from robots.robot import Robot
from robots.robot_file import resolve_robot
from tasks.geometry import Body, create_body, piece_groups
from tasks.task import Task

__all__ = ["Scene", "build_scene", "object_radius", "pedestal"]

log = logging.getLogger(__name__)


def object_radius(task: Task) -> float:
    """The largest distance of any point of the moving object from its origin (m)."""
    pts = np.concatenate(task.moving.pieces)
    return float(np.max(np.linalg.norm(pts, axis=1)))


@dataclass
class Scene:
    """Body ids of one task's scene in ``client``. ``env`` are the static bodies the object and arm must
    not touch; ``moving`` is the held object (dynamic, so contact queries see it)."""

    task: Task
    client: int
    reference: int
    moving: int
    obstacles: list[int]
    floor: int
    names: dict = field(default_factory=dict)
    robot: Robot | None = None  # with_robot=True
    checker: PyBulletArmChecker | None = None  # with_robot=True
    penetration_tol_m: float = 1e-4
    moving_parts: list[int] = field(default_factory=list)  # collision-only copies of the object's piece groups
    _free_run: int = field(default=0, repr=False)  # object checks found free in a row
    _env_cache: set | None = field(default=None, repr=False)

    @property
    def env(self) -> list[int]:
        return [self.reference] + list(self.obstacles)

    def set_object_pose(self, T_world_obj: np.ndarray) -> None:
        p, q = pq_from_pose(T_world_obj)
        pb.resetBasePositionAndOrientation(self.moving, p.tolist(), q.tolist(), physicsClientId=self.client)

    def object_penetration(self, T_world_obj: np.ndarray) -> float:
        """Deepest penetration (m, >= 0) of the moving object into the environment at this pose."""
        self.set_object_pose(T_world_obj)
        pb.performCollisionDetection(physicsClientId=self.client)
        depth = 0.0
        env = self._env_set
        for cp in pb.getContactPoints(bodyA=self.moving, physicsClientId=self.client):
            if cp[2] in env:
                depth = max(depth, -cp[8])
        return depth

    def object_push_out(self, T_world_obj: np.ndarray) -> tuple[float, np.ndarray]:
        """The deepest penetration (m, >= 0) of the object at this pose and the world-frame translation
        (3,) that undoes it (its contact normal times the depth; zero when free)."""
        self.set_object_pose(T_world_obj)
        pb.performCollisionDetection(physicsClientId=self.client)
        depth, push = 0.0, np.zeros(3)
        env = self._env_set
        for cp in pb.getContactPoints(bodyA=self.moving, physicsClientId=self.client):
            if cp[2] in env and -cp[8] > depth:
                depth, push = -cp[8], -cp[8] * np.asarray(cp[7], dtype=float)
        return depth, push

    def object_in_collision_pq(self, p, q) -> bool:
        """Like :meth:`object_in_collision` with the pose as position and xyzw quaternion lists.

        One ``getClosestPoints`` per environment body at the depth ``-penetration_tol_m``, the object first:
        for one object against a few bodies this is a pair test without a broadphase or manifold update,
        fresh each time (no stale contact points); on the wheel (81 convex pieces) against the hub it takes
        56 us against 79 us for ``performCollisionDetection`` and the contact list, with the same answer
        on 2000 poses around the demonstration (the hub first: 82 us). With ``moving_parts``
        (``build_scene(split_object_checks=True)``) the groups are checked one by one, the last one found in
        collision first, and the check stops at the first hit: the same pairs, the same answer, for 30-40 %
        of the time where samples collide. After ``FREE_RUN_WHOLE_CHECK`` free answers in a row (the object
        in the open, where a group-by-group check only adds calls) the whole object is checked again, until
        the next hit."""
        pb.resetBasePositionAndOrientation(self.moving, p, q, physicsClientId=self.client)
        depth = -self.penetration_tol_m
        parts, env = self.moving_parts, self.env
        hit = False
        if not parts or self._free_run >= FREE_RUN_WHOLE_CHECK:
            hit = any(pb.getClosestPoints(self.moving, e, depth, physicsClientId=self.client) for e in env)
        else:
            for i, b in enumerate(parts):
                pb.resetBasePositionAndOrientation(b, p, q, physicsClientId=self.client)
                if any(pb.getClosestPoints(b, e, depth, physicsClientId=self.client) for e in env):
                    if i:
                        parts.insert(0, parts.pop(i))
                    hit = True
                    break
        self._free_run = 0 if hit else self._free_run + 1
        return hit

    def object_clearance_pq(self, p, q, max_m: float) -> float:
        """Distance (m) from the object to the environment, capped at ``max_m``; <= 0 when touching or
        penetrating. For conservative advancement along straight lines."""
        pb.resetBasePositionAndOrientation(self.moving, p, q, physicsClientId=self.client)
        return closest_distance(self.moving, self.env, max_m, self.client)

    @property
    def _env_set(self) -> set:
        """The environment's body ids, built once (the scene's bodies do not change)."""
        if self._env_cache is None:
            self._env_cache = set(self.env)
        return self._env_cache

    def object_in_collision(self, T_world_obj: np.ndarray) -> bool:
        """Object-only check against the environment (no robot), as in the paper's exploration."""
        p, q = pq_from_pose(T_world_obj)
        return self.object_in_collision_pq(p.tolist(), q.tolist())


CHECKING_BREAKING_THRESHOLD_M = 1e-4
#: object checks found free in a row after which Scene.object_in_collision_pq checks the whole object
FREE_RUN_WHOLE_CHECK = 8
PEDESTAL_HALF_M = (0.13, 0.13)  # the footprint of the stand under a raised robot base


def pedestal(client: int, T_world_base: np.ndarray) -> int | None:
    """A stand from the floor up to a raised robot base (a Panda on a table), or None for a base on the
    floor. Static: the arm must not hit it."""
    h = float(T_world_base[2, 3])
    if h < 0.01:
        return None
    half = [PEDESTAL_HALF_M[0], PEDESTAL_HALF_M[1], h / 2 - 0.0005]
    col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=[0.45, 0.47, 0.5, 1], physicsClientId=client)
    p = T_world_base[:3, 3] - np.array([0.0, 0.0, h / 2])
    _, q = pq_from_pose(T_world_base)
    return pb.createMultiBody(0, col, vis, basePosition=p.tolist(), baseOrientation=q.tolist(), physicsClientId=client)


def _object_parts(client: int, body: Body, T_world_body: np.ndarray) -> list[int]:
    """Collision-only static bodies, one per piece group of ``body`` (none for a body of one group), at
    ``T_world_body``, with collision filters that keep them out of every contact query but
    ``getClosestPoints`` (which ignores filters)."""
    groups = piece_groups(body.pieces)
    if len(groups) < 2:
        return []
    parts = []
    for k, g in enumerate(groups):
        part = Body(f"{body.name}_part{k}", tuple(body.pieces[i] for i in g), body.rgba, 0.0)
        b = create_body(client, part, T_world_body, visual=False)
        pb.setCollisionFilterGroupMask(b, -1, 0, 0, physicsClientId=client)
        parts.append(b)
    return parts


def build_scene(task: Task, client: int, with_robot: bool = False, attach: bool = True,
                penetration_tol_m: float = 1e-4, for_rendering: bool = False,
                contact_breaking_threshold_m: float | None = CHECKING_BREAKING_THRESHOLD_M,
                freeze_held: bool = False, split_object_checks: bool = False) -> Scene:
    """Create floor, reference body (hub or shelf), obstacles and the moving object at its start pose.

    ``contact_breaking_threshold_m``: Bullet keeps a pair's contact points from one collision query to the
    next until they drift apart by this much (default 2 cm, for stable physics); a collision checker that
    jumps between configurations then sees stale points of an earlier configuration as penetrations (about
    one false collision in 200 checks near the wheel's studs). Checking scenes use 0.1 mm; pass None to keep
    Bullet's default (physics).

    With ``with_robot`` the task's robot is loaded at its base pose with its held joints, the gripper opened to
    the grasp width, and ``scene.checker`` is an arm collision checker with the object attached by the
    task's grasp (``attach``) or without object. ``freeze_held`` (physics) loads the robot with every joint
    but the arm's and the gripper's fixed at its held value. ``split_object_checks`` (many object-only
    checks: the exploration) adds ``scene.moving_parts``, collision-only bodies of the object's
    :func:`~tasks.geometry.piece_groups`, outside the contact pipeline.
    """
    if contact_breaking_threshold_m is not None:
        pb.setPhysicsEngineParameter(contactBreakingThreshold=contact_breaking_threshold_m, physicsClientId=client)
    floor_vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=[3, 3, 0.005], rgbaColor=[0.82, 0.82, 0.78, 1],
                                     physicsClientId=client)
    floor = pb.createMultiBody(0, -1, floor_vis, basePosition=[0, 0, -0.005], physicsClientId=client)
    ref = create_body(client, task.reference, task.T_world_refbody)
    obst = []
    for o in task.obstacles:
        obst.append(create_body(client, o.body, o.T_world_body))
    mg = task.moving
    mg = Body(mg.name, mg.pieces, mg.rgba, max(mg.mass_kg, 0.01))
    T_world_moving = task.T_world_start if task.T_ref_start is not None else task.T_world_ref
    moving = create_body(client, mg, T_world_moving)
    names = {ref: task.reference.name, moving: task.moving.name, floor: "floor"}
    names.update({b: o.name for b, o in zip(obst, task.obstacles)})
    scene = Scene(task=task, client=client, reference=ref, moving=moving, obstacles=obst, floor=floor, names=names,
                  penetration_tol_m=penetration_tol_m)
    if split_object_checks:
        scene.moving_parts = _object_parts(client, task.moving, T_world_moving)
    if with_robot:
        spec = resolve_robot(task.robot.robot_ref)
        ped = pedestal(client, task.T_world_base)
        if ped is not None:
            obst.append(ped)
            names[ped] = "pedestal"
        robot = Robot.load(client, spec, task.T_world_base, task.robot.joints, for_rendering=for_rendering,
                           freeze_held=freeze_held)
        robot.set_gripper(task.gripper_opening_m)
        scene.robot = robot
        scene.checker = PyBulletArmChecker(robot, scene.env, moving if attach else None,
                                           task.T_tool_object if attach else None, penetration_tol_m, names=names)
        names[robot.body] = robot.name
    return scene
