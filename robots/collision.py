"""Collision checking for "arm configuration + attached object" (PyBullet behind a Protocol).

One ``performCollisionDetection`` plus filtered ``getContactPoints`` per check. Pairs that cannot matter
are filtered once at construction: links that never move relative to each other, adjacent links, and
self-collision pairs that sampling shows never (or always) collide (:mod:`robots.self_collision`). A hull
contact of a pair whose hulls overlap falsely is confirmed on the real meshes before it counts.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Protocol, Sequence, runtime_checkable

import numpy as np

from pipeline.core.bullet import closest_distance, pb
from mocap_io.transforms import pq_from_pose
from robots.robot import Robot
from robots.self_collision import MeshConfirmer, arm_links, collision_links, self_collision_pairs

__all__ = ["CollisionChecker", "Contact", "PyBulletArmChecker"]

log = logging.getLogger(__name__)


@runtime_checkable
class CollisionChecker(Protocol):
    """What planners need: is this arm configuration (with its attached object) in collision?"""

    def in_collision(self, q: np.ndarray) -> bool: ...


@dataclass(frozen=True)
class Contact:
    """A penetrating contact: bodies/links by name, depth in metres (positive = penetration)."""

    a: str
    b: str
    depth_m: float
    position: tuple


class PyBulletArmChecker:
    """Arm + attached object collision checker in one PyBullet client.

    Checks: arm self-collision (sampled pair list), robot vs environment bodies, attached object vs
    environment, attached object vs robot except the gripper links that hold it. ``penetration_tol_m``:
    contacts shallower than this count as touching, not colliding. Only arm links can change collision
    status (the rest of the robot and the scene are static), so robot-environment pairs are filtered to
    those of arm links.
    """

    def __init__(self, robot: Robot, env_bodies: Sequence[int], attached_body: int | None = None,
                 T_tool_object: np.ndarray | None = None, penetration_tol_m: float = 1e-4,
                 pairs: dict | None = None, names: dict | None = None):
        self.robot = robot
        self.client = robot.client
        self.env_bodies = list(env_bodies)
        self.attached = attached_body
        self.T_tool_object = None if T_tool_object is None else np.asarray(T_tool_object, dtype=float)
        if (attached_body is None) != (self.T_tool_object is None):
            raise ValueError("attached_body and T_tool_object go together")
        self.tol = float(penetration_tol_m)
        self._grasp = None  # (T_tool_object it was made from, position, quaternion)
        self.names = dict(names or {})  # body id -> name, for contact reports
        self.n_checks = 0
        c, body = self.client, robot.body
        self.arm_links = set(arm_links(robot))
        self._links = collision_links(robot)
        pairs = pairs or self_collision_pairs(robot.spec)
        idx = robot.link_index
        confirm = pairs.get("confirm_on_meshes", [])
        keep = {tuple(sorted((idx[a], idx[b]))) for a, b in list(pairs["check"]) + list(confirm)}
        self.confirmer = MeshConfirmer(robot, confirm) if confirm else None
        # self pairs: only those in `keep`
        for i, a in enumerate(self._links):
            for b in self._links[i + 1:]:
                if tuple(sorted((a, b))) not in keep:
                    pb.setCollisionFilterPair(body, body, a, b, 0, physicsClientId=c)
        # robot vs env: static robot links never change status -> skip them
        static = [j for j in self._links if j not in self.arm_links]
        for e in self.env_bodies:
            for j in static:
                pb.setCollisionFilterPair(body, e, j, -1, 0, physicsClientId=c)
        if self.attached is not None:
            grip = {idx[n] for n in (robot.spec.gripper.links if robot.spec.gripper else ())} | {robot.tool_link}
            for j in grip:
                pb.setCollisionFilterPair(body, self.attached, j, -1, 0, physicsClientId=c)
            pb.changeDynamics(self.attached, -1, mass=max(pb.getDynamicsInfo(self.attached, -1, physicsClientId=c)[0], 0.1),
                              physicsClientId=c)
        self._watched = [body] + ([self.attached] if self.attached is not None else [])
        # contacts that count: robot-robot (self), robot-env, robot-attached, attached-env; anything else
        # in the world (e.g. a free object that is not attached) is ignored
        self._others = {body} | set(self.env_bodies) | ({self.attached} if self.attached is not None else set())

    def for_physics(self) -> None:
        """Switch off, in this client, the falsely overlapping pairs that checks confirm on the real meshes:
        physics would push their overlapping hulls apart (the planned path was checked on the real meshes)."""
        if self.confirmer is not None:
            for a, b in self.confirmer.pairs:
                pb.setCollisionFilterPair(self.robot.body, self.robot.body, a, b, 0, physicsClientId=self.client)

    def set_configuration(self, q: np.ndarray) -> None:
        """Set the arm and carry the attached object along. The tool pose is read back from PyBullet, which
        has just computed the link transforms (cheaper than a second FK in numpy: ~60 vs ~160 us). A joint
        reset already updates every link's transform and collision object, so the read asks for no second
        forward kinematics of the whole robot (the same checks and distances on 2,700 PR2 configurations,
        10-30 us less a configuration)."""
        self.robot.set_arm(q)
        if self.attached is not None:
            if self._grasp is None or self._grasp[0] is not self.T_tool_object:
                gp, gq = pq_from_pose(self.robot.T_link_tool @ self.T_tool_object)
                self._grasp = (self.T_tool_object, gp.tolist(), gq.tolist())
            st = pb.getLinkState(self.robot.body, self.robot.tool_link, computeForwardKinematics=0,
                                 physicsClientId=self.client)  # the tool link; the grasp is in its frame
            p, quat = pb.multiplyTransforms(st[4], st[5], self._grasp[1], self._grasp[2], physicsClientId=self.client)
            pb.resetBasePositionAndOrientation(self.attached, p, quat, physicsClientId=self.client)

    def holding_penetration(self, q: np.ndarray) -> tuple[str, float]:
        """(link, depth m >= 0): the deepest that a link holding the object (the gripper's links and the
        tool link, which every check leaves out against the object) goes into it at ``q``; ("", 0.0) when
        none does. ``getClosestPoints`` ignores the collision filters, which is what this needs."""
        if self.attached is None:
            return "", 0.0
        self.set_configuration(q)
        r = self.robot
        grip = [r.link_index[n] for n in (r.spec.gripper.links if r.spec.gripper else ())] + [r.tool_link]
        worst = ("", 0.0)
        for j in dict.fromkeys(grip):
            for cp in pb.getClosestPoints(r.body, self.attached, 0.0, linkIndexA=j, physicsClientId=self.client):
                if -cp[8] > worst[1]:
                    worst = (self._name(r.body, j), -cp[8])
        return worst

    def contacts(self, q: np.ndarray) -> list[Contact]:
        """All penetrating contacts deeper than the tolerance at configuration ``q``."""
        self.set_configuration(q)
        pb.performCollisionDetection(physicsClientId=self.client)
        out = []
        seen = set()
        real: dict = {}
        for b in self._watched:
            for cp in pb.getContactPoints(bodyA=b, physicsClientId=self.client):
                if cp[8] < -self.tol and cp[2] in self._others and self._real(cp, real):
                    key = (cp[1], cp[3], cp[2], cp[4])
                    if key in seen:
                        continue
                    seen.add(key)
                    seen.add((cp[2], cp[4], cp[1], cp[3]))
                    out.append(Contact(self._name(cp[1], cp[3]), self._name(cp[2], cp[4]), -cp[8], cp[5]))
        return out

    def in_collision(self, q: np.ndarray, tol_m: float | None = None) -> bool:
        """Any contact deeper than ``tol_m`` (default the checker's ``penetration_tol_m``) at q. Planners
        pass a stricter tolerance than the validator's, so that two samplings of the same edge at the same
        resolution do not disagree about a grazing contact."""
        self.n_checks += 1
        self.set_configuration(q)
        pb.performCollisionDetection(physicsClientId=self.client)
        lim = -(self.tol if tol_m is None else tol_m)
        real: dict = {}
        for b in self._watched:
            for cp in pb.getContactPoints(bodyA=b, physicsClientId=self.client):
                if cp[8] < lim and cp[2] in self._others and self._real(cp, real):
                    return True
        return False

    def _real(self, cp, memo: dict) -> bool:
        """A contact counts unless it is between the hulls of a falsely overlapping self pair whose real
        meshes do not meet (asked once per pair and check)."""
        if self.confirmer is None or cp[1] != cp[2] or cp[1] != self.robot.body:
            return True
        p = (cp[3], cp[4]) if cp[3] < cp[4] else (cp[4], cp[3])
        if p not in self.confirmer.pairs:
            return True
        if p not in memo:
            memo[p] = self.confirmer.real(*p)
        return memo[p]

    def clearance(self, q: np.ndarray, max_m: float) -> float:
        """Distance (m) from the arm links and the attached object to the environment bodies at q, capped
        at ``max_m`` (<= 0 when touching). Self-distances are not included. For conservative advancement
        along edges: a motion that moves no point by more than this cannot reach the environment."""
        return min(self.clearances(q, max_m, max_m))

    def clearances(self, q: np.ndarray, object_max_m: float | None, arm_max_m: float | None,
                   set_q: bool = True) -> tuple[float, float]:
        """(object, arm) distances (m) to the environment at q, each capped at its ``*_max_m``; a part whose
        cap is None is not queried (its cap is returned as inf). The cost of a query grows with the cap (more
        close point pairs between the compound shapes), so callers that know roughly how close a part is
        pass a small cap. ``set_q=False`` when the configuration is already set."""
        if set_q:
            self.set_configuration(q)
        c, body, arm = self.client, self.robot.body, self.arm_links
        d_arm = np.inf if arm_max_m is None else float(arm_max_m)
        if arm_max_m is not None:
            for e in self.env_bodies:
                for cp in pb.getClosestPoints(body, e, arm_max_m, physicsClientId=c):
                    if cp[3] in arm and cp[8] < d_arm:
                        d_arm = cp[8]
        d_obj = np.inf if object_max_m is None or self.attached is None else self._object_distance(float(object_max_m))
        return d_obj, d_arm

    def object_clearance(self, q: np.ndarray, max_m: float) -> float:
        """The attached object's distance (m) to the environment at q, capped at ``max_m``, without setting
        the arm: the object is placed by the arm model's forward kinematics (Pinocchio, ~2 us against ~25 us
        for a joint reset of the whole robot and the read of its tool link). The robot's joints stay where
        they were, so a following query of the arm must set q (``clearances(..., set_q=True)``)."""
        p, quat = pq_from_pose(self.robot.fk(q) @ self.T_tool_object)
        pb.resetBasePositionAndOrientation(self.attached, p.tolist(), quat.tolist(), physicsClientId=self.client)
        return self._object_distance(float(max_m))

    def _object_distance(self, max_m: float) -> float:
        """The attached object's distance (m) to the environment where it is now, capped at ``max_m``."""
        return closest_distance(self.attached, self.env_bodies, max_m, self.client)

    def _name(self, body: int, link: int) -> str:
        if body == self.robot.body:
            return f"{self.robot.name}/{self.robot.link_name.get(link, link)}"
        if body == self.attached:
            return "attached"
        n = self.names.get(body) or pb.getBodyInfo(body, physicsClientId=self.client)[1].decode() or f"body{body}"
        return n if link < 0 else f"{n}/{link}"

