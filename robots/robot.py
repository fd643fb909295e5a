"""A robot of a robot file in PyBullet: loading, joints, gripper, and world-frame kinematics for planners.

``T_world_base`` places the arm's base, the URDF's root link (PyBullet's base frame). FK, Jacobians and IK
run on Pinocchio (:mod:`robots.kinematics`) with the held joints folded in; PyBullet is used for
collision checking, physics and pictures only.
"""
from __future__ import annotations

import logging
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.core.bullet import pb
from mocap_io.atomic import atomic_write_bytes, atomic_write_text
from mocap_io.transforms import axis_angle_matrix, inv_pose, make_pose, matrix_to_rpy, pose_from_pq, pq_from_pose, rpy_to_matrix
from pipeline.core.quiet import c_stdout_silenced
from pipeline.core.diskcache import DiskCache, digest
from robots.kinematics import ArmKinematics, IKConfig, IKResult
from robots.robot_file import GripperMode, RobotSpec

__all__ = ["Robot", "ArmModel", "ArmLimits", "DEFAULT_ACCEL_RAD_S2", "render_urdf", "frozen_urdf"]

log = logging.getLogger(__name__)

#: acceleration limit (rad/s^2) of a joint whose robot file gives none
DEFAULT_ACCEL_RAD_S2 = 1.5


@dataclass(frozen=True)
class ArmLimits:
    """Per arm joint: position limits (rad or m), continuous flags, velocity (rad/s), acceleration
    (rad/s^2) and effort (N m) limits."""

    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    effort: np.ndarray


_RENDER = DiskCache("render", ".urdf")  # URDFs for rendering, their STL meshes with repaired normals
_RENDER_MESHES = DiskCache("render_meshes", ".stl")
_FROZEN = DiskCache("frozen_urdf", ".urdf")  # URDFs with the held joints fixed

def _fix_stl_normals(src: Path, dst: Path) -> None:
    """Binary STL with its facet normals recomputed from the vertices (some files store zeros, which
    ER_TINY_RENDERER shades black)."""
    data = src.read_bytes()
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0]) if len(data) >= 84 else -1
    if n < 0 or len(data) != 84 + 50 * n:  # ASCII STL: keep as it is
        atomic_write_bytes(dst, data)
        return
    dt = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    tri = np.frombuffer(data, dtype=dt, count=n, offset=84).copy()
    v = tri["v"].astype(float)
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    tri["n"] = nrm.astype("<f4")
    atomic_write_bytes(dst, data[:84] + tri.tobytes())


def render_urdf(urdf: Path) -> Path:
    """A URDF for rendering: ``urdf`` with its STL meshes replaced by copies with repaired normals in the
    user cache. Geometry is identical; made once per URDF."""
    text = Path(urdf).read_text()

    def repl(m: re.Match) -> str:
        src = Path(m.group(1))
        if src.suffix.lower() != ".stl":
            return m.group(0)
        target, _ = _RENDER_MESHES.fetch(digest(src.read_bytes()), lambda f: _fix_stl_normals(src, f), name=src.stem)
        return f'filename="{target}"'

    out, _ = _RENDER.fetch(digest(text), lambda f: atomic_write_text(f, re.sub(r'filename="([^"]+)"', repl, text)),
                           name=Path(urdf).stem)
    return out


def _freeze_joint(joint: ET.Element, value: float) -> None:
    """Make a movable URDF joint fixed at ``value`` (rad or m): its motion is folded into its origin."""
    o = joint.find("origin")
    if o is None:
        o = ET.SubElement(joint, "origin")
    xyz = np.array([float(v) for v in o.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in o.get("rpy", "0 0 0").split()])
    ax = joint.find("axis")
    axis = np.array([float(v) for v in (ax.get("xyz", "1 0 0") if ax is not None else "1 0 0").split()])
    T = make_pose(rpy_to_matrix(rpy), xyz)
    if joint.get("type") == "prismatic":
        T = T @ make_pose(None, axis / np.linalg.norm(axis) * value)
    else:
        T = T @ make_pose(axis_angle_matrix(axis, value), None)
    o.set("xyz", " ".join(f"{v:.12g}" for v in T[:3, 3]))
    o.set("rpy", " ".join(f"{v:.12g}" for v in matrix_to_rpy(T[:3, :3])))
    joint.set("type", "fixed")
    for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
        for e in joint.findall(tag):
            joint.remove(e)


def frozen_urdf(urdf: Path, movable: set[str], values: dict[str, float]) -> Path:
    """``urdf`` with every movable joint outside ``movable`` made fixed at its value in ``values`` (0 when
    absent). Physics with a held joint as a stiff motor still integrates it: the PR2's 30 joints cost
    3.4x the physics time of its 7 arm joints and 6 gripper joints alone. Made once per input, in the user
    cache."""
    text = Path(urdf).read_text()
    key = digest(text, sorted(movable), sorted((k, round(float(v), 9)) for k, v in values.items()))

    def make(out: Path) -> None:
        root = ET.fromstring(text)
        for j in root.iter("joint"):
            if j.get("type") in ("revolute", "continuous", "prismatic") and j.get("name") not in movable:
                _freeze_joint(j, float(values.get(j.get("name"), 0.0)))
        atomic_write_text(out, ET.tostring(root, encoding="unicode"))

    return _FROZEN.fetch(key, make, name=Path(urdf).stem)[0]


class Robot:
    """A robot file's robot loaded into an explicit PyBullet client. Use :meth:`load`.

    ``self.kin`` is the arm's Pinocchio kinematics in the URDF root's coordinates, ``T_world_base`` the URDF
    root in the world (a task places ``[arm] root``); :meth:`fk` / :meth:`ik` work in the world frame. ``tool_link`` is the PyBullet index of the tool link, ``T_link_tool`` the
    tool frame in it.
    """

    def __init__(self, client: int, body: int, spec: RobotSpec, T_world_base: np.ndarray, fixed: dict):
        self.client, self.body, self.spec = client, body, spec
        self.name = spec.name
        self.T_world_base = np.array(T_world_base, dtype=float)
        self.T_base_world = inv_pose(self.T_world_base)
        self.fixed = dict(spec.fixed)
        self.fixed.update(fixed)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {pb.getBodyInfo(body, physicsClientId=client)[0].decode(): -1}
        for j in range(pb.getNumJoints(body, physicsClientId=client)):
            info = pb.getJointInfo(body, j, physicsClientId=client)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.link_name = {v: k for k, v in self.link_index.items()}
        self.arm_joints = [self.joint_index[n] for n in spec.arm_joints]
        self.tool_link = self.link_index[spec.tool_link]
        self.T_link_tool = np.array(spec.T_link_tool, dtype=float)
        self.kin: ArmKinematics = spec.kinematics(fixed)
        k = self.kin
        vel = k.velocity_limits if spec.velocity_rad_s is None else spec.velocity_rad_s
        acc = np.full(k.dof, DEFAULT_ACCEL_RAD_S2) if spec.acceleration_rad_s2 is None else spec.acceleration_rad_s2
        self.limits = ArmLimits(k.lower.copy(), k.upper.copy(), k.continuous.copy(), np.array(vel, dtype=float),
                                np.array(acc, dtype=float), k.effort_limits.copy())
        self._gripper_table: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, client: int, spec: RobotSpec, T_world_base: np.ndarray | None = None, fixed: dict | None = None,
             self_collision: bool = True, for_rendering: bool = False, urdf: Path | None = None,
             freeze_held: bool = False) -> "Robot":
        """Load the robot with a fixed base at ``T_world_base``, the held joints at the robot file's values
        overridden by ``fixed`` (a task's, e.g. the PR2's torso height), the arm at its rest configuration.
        ``for_rendering`` uses meshes with repaired normals; ``urdf`` replaces the robot file's URDF (the
        collision URDF of :mod:`robots.collision`). ``freeze_held`` makes every joint but the arm's and the
        gripper's fixed at its held value (physics: :func:`frozen_urdf`)."""
        T = np.eye(4) if T_world_base is None else np.asarray(T_world_base, dtype=float)
        T = T @ inv_pose(spec.T_urdfroot_root)  # the base pose places [arm] root; PyBullet takes the URDF's root
        p, q = pq_from_pose(T)
        flags = pb.URDF_USE_SELF_COLLISION if self_collision else 0
        f = Path(urdf or spec.urdf)
        if freeze_held:
            values = dict(spec.fixed)
            values.update(fixed or {})
            f = frozen_urdf(f, set(spec.arm_joints) | set(spec.gripper.joints if spec.gripper else ()), values)
        if for_rendering:
            f = render_urdf(f)
        with c_stdout_silenced():
            body = pb.loadURDF(str(f), basePosition=p.tolist(), baseOrientation=q.tolist(),
                               useFixedBase=True, flags=flags, physicsClientId=client)
        robot = cls(client, body, spec, T, dict(fixed or {}))
        if robot.fixed:
            robot.set_joints(list(robot.fixed), list(robot.fixed.values()))
        robot.set_arm(spec.rest)
        if spec.gripper is not None:
            robot.set_gripper(spec.gripper.max_opening_m)
        return robot

    def set_base(self, T_world_base: np.ndarray) -> None:
        """Move the robot's base, the robot file's ``[arm] root`` (a placement search tries many)."""
        self.T_world_base = np.array(T_world_base, dtype=float) @ inv_pose(self.spec.T_urdfroot_root)
        self.T_base_world = inv_pose(self.T_world_base)
        p, q = pq_from_pose(self.T_world_base @ self._T_base_com())
        pb.resetBasePositionAndOrientation(self.body, p.tolist(), q.tolist(), physicsClientId=self.client)

    def _T_base_com(self) -> np.ndarray:
        """The base's centre-of-mass frame in its URDF link frame: PyBullet places and reports a base by the
        former."""
        dyn = pb.getDynamicsInfo(self.body, -1, physicsClientId=self.client)
        return pose_from_pq(np.array(dyn[3]), np.array(dyn[4]))

    # ------------------------------------------------------------------ joints
    def set_joint(self, name: str, value: float) -> None:
        pb.resetJointState(self.body, self.joint_index[name], float(value), physicsClientId=self.client)

    def set_joints(self, names, values) -> None:
        idx = [self.joint_index[n] for n in names]
        pb.resetJointStatesMultiDof(self.body, idx, [[float(v)] for v in values], physicsClientId=self.client)

    def set_arm(self, q: np.ndarray) -> None:
        """Set the arm joints (radians) without physics (one multi-dof call)."""
        pb.resetJointStatesMultiDof(self.body, self.arm_joints, [[float(v)] for v in q], physicsClientId=self.client)

    def get_arm(self) -> np.ndarray:
        return np.array([s[0] for s in pb.getJointStates(self.body, self.arm_joints, physicsClientId=self.client)])

    # ------------------------------------------------------------------ gripper
    def gripper_values(self, opening_m: float) -> np.ndarray:
        """The gripper joints' values that leave ``opening_m`` between the fingertips."""
        g = self.spec.gripper
        if g is None:
            return np.zeros(0)
        if g.mode is GripperMode.LINEAR:
            return g.linear_values(min(opening_m, g.max_opening_m))
        if self._gripper_table is None:
            self._gripper_table = self._measure_gripper()
        gaps, angles = self._gripper_table
        return np.full(len(g.joints), float(np.interp(opening_m, gaps, angles)))

    def _measure_gripper(self) -> tuple[np.ndarray, np.ndarray]:
        """Fingertip gap (m) over the gripper joints' range (all joints at the same value), increasing."""
        g = self.spec.gripper
        angles = np.linspace(g.range[0], g.range[1], 23)
        a_tip, b_tip = (self.link_index[n] for n in g.fingertips)
        gaps = []
        for a in angles:
            self.set_joints(g.joints, [a] * len(g.joints))
            cps = pb.getClosestPoints(self.body, self.body, 1.0, a_tip, b_tip, physicsClientId=self.client)
            gaps.append(min(c[8] for c in cps) if cps else np.nan)
        gaps = np.array(gaps)
        ok = np.isfinite(gaps)
        order = np.argsort(gaps[ok])
        return gaps[ok][order], angles[ok][order]

    def set_gripper(self, opening_m: float) -> None:
        """Open the gripper so that ``opening_m`` (metres) separates the fingertips."""
        if self.spec.gripper is not None and self.spec.gripper.joints:
            self.set_joints(self.spec.gripper.joints, self.gripper_values(opening_m))

    @property
    def gripper_joints(self) -> list[int]:
        g = self.spec.gripper
        return [] if g is None else [self.joint_index[n] for n in g.joints]

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_world_tool`` for arm configuration ``q``."""
        return self.T_world_base @ self.kin.fk(q)

    def ik(self, T_world_tool: np.ndarray, rng: np.random.Generator, q_seed: np.ndarray | None = None,
           cfg: IKConfig = IKConfig()) -> IKResult:
        """IK of the arm to a world-frame tool pose; see :meth:`ArmKinematics.ik`."""
        return self.kin.ik(self.T_base_world @ T_world_tool, rng, q_seed=q_seed, cfg=cfg)

    def model(self) -> "ArmModel":
        """The arm as a world-frame ``RobotModel`` (see :mod:`pipeline.planning.problem`)."""
        return ArmModel(self.kin, self.T_world_base)

    def link_pose(self, j: int) -> np.ndarray:
        """``T_world_link`` of link ``j`` (PyBullet index, -1 the base) as PyBullet computes it for the
        current joint state, in the URDF link frame."""
        c = self.client
        if j < 0:
            p, q = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
            return pose_from_pq(np.array(p), np.array(q)) @ inv_pose(self._T_base_com())
        s = pb.getLinkState(self.body, j, computeForwardKinematics=True, physicsClientId=c)
        return pose_from_pq(np.array(s[4]), np.array(s[5]))

    def tool_link_pose(self) -> np.ndarray:
        """``T_world_link`` of the tool link as PyBullet computes it for the current joint state."""
        return self.link_pose(self.tool_link)

    def pybullet_tool_pose(self) -> np.ndarray:
        """``T_world_tool`` as PyBullet computes it for the current joint state (for cross-checks)."""
        return self.tool_link_pose() @ self.T_link_tool


class ArmModel:
    """World-frame kinematics of the arm for planners: ``fk``, ``jacobian`` (rows v; w in the world, of the
    tool origin or a point given in tool coordinates), ``joint_origins`` and limits. No PyBullet client:
    picklable."""

    def __init__(self, kin: ArmKinematics, T_world_base: np.ndarray):
        self.kin = kin
        self.T_world_base = np.asarray(T_world_base, dtype=float)
        self._R = self.T_world_base[:3, :3]
        self.continuous = kin.continuous
        # continuous joints get two turns, so that a planner never meets an artificial limit at +-pi while
        # turning the wrist; the executed joint takes any angle
        self.lower = np.where(kin.continuous, -2 * np.pi, kin.lower)
        self.upper = np.where(kin.continuous, 2 * np.pi, kin.upper)
        self.velocity_limits = kin.velocity_limits

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.T_world_base @ self.kin.fk(q)

    def jacobian(self, q: np.ndarray, point_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        J, T = self.kin.jacobian(q, point_tool)
        Jw = np.empty_like(J)
        Jw[:3] = self._R @ J[:3]
        Jw[3:] = self._R @ J[3:]
        return Jw, self.T_world_base @ T

    def joint_origins(self, q: np.ndarray) -> np.ndarray:
        return self.kin.joint_origins(q) @ self._R.T + self.T_world_base[:3, 3]
