"""Collision checking for "arm configuration + attached object" (PyBullet behind a Protocol).

One ``performCollisionDetection`` plus filtered ``getContactPoints`` per check. Pairs that cannot matter
are filtered once at construction: links that never move relative to each other, adjacent links, and
self-collision pairs that sampling shows never (or always) collide. The pairs are found per robot file by
sampling and cached (``robots/data/<robot>_self_collision_pairs.json`` for the built-in robots).
"""
from __future__ import annotations

import json
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence, runtime_checkable

import numpy as np

from pipeline.bullet import pb
from mocap_io.transforms import pq_from_pose
from pipeline.paths import user_cache_dir
from .robot import Robot

__all__ = ["CollisionChecker", "Contact", "PyBulletArmChecker", "self_collision_pairs", "DELIBERATE_DISABLED"]

log = logging.getLogger(__name__)

#: pairs whose convex hulls overlap in reachable poses while the real links cannot touch
DELIBERATE_DISABLED = [("r_upper_arm_link", "r_forearm_link"), ("r_upper_arm_link", "r_forearm_roll_link"),
                       ("r_upper_arm_link", "r_elbow_flex_link"), ("r_upper_arm_roll_link", "r_elbow_flex_link"),
                       ("r_forearm_link", "r_gripper_l_finger_link"), ("r_forearm_link", "r_gripper_r_finger_link"),
                       ("r_forearm_link", "r_gripper_l_finger_tip_link"), ("r_forearm_link", "r_gripper_r_finger_tip_link")]
DATA_DIR = Path(__file__).parent / "data"


def pairs_data_file(robot_name: str) -> Path:
    """The package data file of a built-in robot's sampled self-collision pairs."""
    return DATA_DIR / f"{robot_name}_self_collision_pairs.json"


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


def _arm_links(robot: Robot) -> list[int]:
    """Links moved by the arm joints (everything distal to the first arm joint)."""
    first = robot.arm_joints[0]
    out = []
    for j in range(pb.getNumJoints(robot.body, physicsClientId=robot.client)):
        k = j
        while k >= 0:
            if k == first:
                out.append(j)
                break
            k = pb.getJointInfo(robot.body, k, physicsClientId=robot.client)[16]
    return out


def _collision_links(robot: Robot) -> list[int]:
    out = []
    for j in [-1] + list(range(pb.getNumJoints(robot.body, physicsClientId=robot.client))):
        if pb.getCollisionShapeData(robot.body, j, physicsClientId=robot.client):
            out.append(j)
    return out


def self_collision_pairs(robot: Robot, n_samples: int = 3000, seed: int = 0, recompute: bool = False) -> dict:
    """Arm self-collision pairs to check, found once by sampling and cached.

    Returns ``{"check": [[link_a, link_b], ...], "disabled": {...reason: pairs}}`` by link name. The cache
    is the package data file when its key (the robot file's digest) matches, else
    ``$XDG_CACHE_HOME/lfd_pr2/``. The held joints that a task may set (``[collision] sample_fixed``) are
    sampled over their limits too.
    """
    spec = robot.spec
    key = {"robot_digest": spec.digest, "n_samples": n_samples, "seed": seed}
    user = user_cache_dir(f"{spec.name}_{spec.digest}_self_collision_pairs.json")
    if not recompute:
        for f in (pairs_data_file(spec.name), user):
            try:
                d = json.loads(f.read_text())
                if d.get("key") == key:
                    return d
            except (OSError, ValueError):
                pass
    c, body = robot.client, robot.body
    arm = set(_arm_links(robot))
    links = _collision_links(robot)
    name = robot.link_name
    parent = {j: pb.getJointInfo(body, j, physicsClientId=c)[16] for j in links if j >= 0}
    pairs = [(a, b) for i, a in enumerate(links) for b in links[i + 1:] if (a in arm) != (b in arm) or (a in arm and b in arm)]
    adjacent = {(a, b) for a, b in pairs if parent.get(a) == b or parent.get(b) == a}
    rng = np.random.default_rng(seed)
    counts = {p: 0 for p in pairs}
    q0 = robot.get_arm()
    vary = {n: pb.getJointInfo(body, robot.joint_index[n], physicsClientId=c)[8:10] for n in spec.sample_fixed}
    for _ in range(n_samples):
        robot.set_arm(robot.kin.random_q(rng))
        for n, (lo, hi) in vary.items():
            robot.set_joint(n, rng.uniform(lo, hi))
        pb.performCollisionDetection(physicsClientId=c)
        hit = set()
        for cp in pb.getContactPoints(body, body, physicsClientId=c):
            if cp[8] < 0:
                a, b = sorted((cp[3], cp[4]))
                hit.add((a, b))
        for p in hit:
            if p in counts:
                counts[p] += 1
    robot.set_arm(q0)
    for n in vary:
        robot.set_joint(n, robot.fixed.get(n, 0.0))
    deliberate = {tuple(sorted(p)) for p in DELIBERATE_DISABLED}
    check, never, always, adj, delib = [], [], [], [], []
    for (a, b), n in counts.items():
        nm = tuple(sorted((name[a], name[b])))
        if nm in deliberate:
            delib.append(nm)
        elif (a, b) in adjacent:
            adj.append(nm)
        elif n == 0:
            never.append(nm)
        elif n >= 0.95 * n_samples:
            always.append(nm)
        else:
            check.append(nm)
    d = {"key": key, "check": sorted(check),
         "disabled": {"adjacent": sorted(adj), "never_in_samples": sorted(never),
                      "always_in_samples": sorted(always), "deliberate": sorted(delib)},
         "counts": {f"{name[a]}|{name[b]}": n for (a, b), n in counts.items() if n}}
    try:
        user.parent.mkdir(parents=True, exist_ok=True)
        tmp = user.with_suffix(".tmp")
        tmp.write_text(json.dumps(d, indent=1))
        os.replace(tmp, user)
    except OSError as e:
        log.warning("could not cache self-collision pairs in %s: %s", user, e)
    return d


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
        self.arm_links = set(_arm_links(robot))
        self._links = _collision_links(robot)
        pairs = pairs or self_collision_pairs(robot)
        idx = robot.link_index
        keep = {tuple(sorted((idx[a], idx[b]))) for a, b in pairs["check"]}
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

    def set_configuration(self, q: np.ndarray) -> None:
        """Set the arm and carry the attached object along. The tool pose is read back from PyBullet, which
        has just computed the link transforms (cheaper than a second FK in numpy: ~60 vs ~160 us)."""
        self.robot.set_arm(q)
        if self.attached is not None:
            if self._grasp is None or self._grasp[0] is not self.T_tool_object:
                gp, gq = pq_from_pose(self.robot.T_link_tool @ self.T_tool_object)
                self._grasp = (self.T_tool_object, gp.tolist(), gq.tolist())
            st = pb.getLinkState(self.robot.body, self.robot.tool_link, computeForwardKinematics=1,
                                 physicsClientId=self.client)  # the tool link; the grasp is in its frame
            p, quat = pb.multiplyTransforms(st[4], st[5], self._grasp[1], self._grasp[2], physicsClientId=self.client)
            pb.resetBasePositionAndOrientation(self.attached, p, quat, physicsClientId=self.client)

    def contacts(self, q: np.ndarray) -> list[Contact]:
        """All penetrating contacts deeper than the tolerance at configuration ``q``."""
        self.set_configuration(q)
        pb.performCollisionDetection(physicsClientId=self.client)
        out = []
        seen = set()
        for b in self._watched:
            for cp in pb.getContactPoints(bodyA=b, physicsClientId=self.client):
                if cp[8] < -self.tol and cp[2] in self._others:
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
        for b in self._watched:
            for cp in pb.getContactPoints(bodyA=b, physicsClientId=self.client):
                if cp[8] < lim and cp[2] in self._others:
                    return True
        return False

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
        d_obj = np.inf if object_max_m is None or self.attached is None else float(object_max_m)
        d_arm = np.inf if arm_max_m is None else float(arm_max_m)
        for e in self.env_bodies:
            if arm_max_m is not None:
                for cp in pb.getClosestPoints(body, e, arm_max_m, physicsClientId=c):
                    if cp[3] in arm and cp[8] < d_arm:
                        d_arm = cp[8]
            if object_max_m is not None and self.attached is not None:
                for cp in pb.getClosestPoints(self.attached, e, object_max_m, physicsClientId=c):
                    if cp[8] < d_obj:
                        d_obj = cp[8]
        return d_obj, d_arm

    def _name(self, body: int, link: int) -> str:
        if body == self.robot.body:
            return f"{self.robot.name}/{self.robot.link_name.get(link, link)}"
        if body == self.attached:
            return "attached"
        n = self.names.get(body) or pb.getBodyInfo(body, physicsClientId=self.client)[1].decode() or f"body{body}"
        return n if link < 0 else f"{n}/{link}"


def collision_urdf(spec) -> Path:
    """The URDF that collision checking loads for robot ``spec``: its own, or (once the sampled pairs name
    links whose convex hulls overlap falsely) a copy with those links' meshes decomposed."""
    return spec.urdf
