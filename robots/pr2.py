"""The PR2 in PyBullet: URDF and meshes from the installed ``example-robot-data`` package.

Frames: ``T_world_base`` places the URDF root ``base_footprint`` (on the floor, PyBullet's base frame); the right arm (7 joints) is the planning group; the tool
frame is ``r_gripper_tool_frame`` (x = approach direction, fingers close along y). FK/IK run on a numpy
chain parsed from the same URDF (see :mod:`robots.kinematics`), with the torso height folded in.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import logging
import re
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pipeline.bullet import pb
from mocap_io.atomic import atomic_write_text
from mocap_io.transforms import inv_pose, pose_from_pq, pq_from_pose
from pipeline._quiet import c_stdout_silenced
from pipeline.errors import IKError, ModelError
from pipeline.paths import user_cache_dir
from .kinematics import IKConfig, IKResult, KinematicChain, chain_from_urdf

__all__ = ["PR2", "PR2ArmModel", "R_ARM_JOINTS", "L_ARM_PARKED", "R_ARM_SIDE", "pr2_urdf_path", "pr2_share_dir", "IKError"]

log = logging.getLogger(__name__)

R_ARM_JOINTS = ["r_shoulder_pan_joint", "r_shoulder_lift_joint", "r_upper_arm_roll_joint", "r_elbow_flex_joint",
                "r_forearm_roll_joint", "r_wrist_flex_joint", "r_wrist_roll_joint"]
L_ARM_JOINTS = [n.replace("r_", "l_", 1) for n in R_ARM_JOINTS]
#: left arm folded down at the robot's left side, out of the right arm's workspace (radians). PR2's
#: standard tuck crosses the chest and its hull overlaps r_shoulder_pan_link in most pan angles.
L_ARM_PARKED = np.array([1.5, 1.3, 0.0, -2.2, 0.0, -0.5, 0.0])
#: a right-arm configuration beside the body, clear of everything (radians)
R_ARM_SIDE = np.array([-1.2, 1.0, -1.5, -1.7, 0.0, -0.8, 0.0])
R_FINGER_JOINTS = ["r_gripper_l_finger_joint", "r_gripper_r_finger_joint", "r_gripper_l_finger_tip_joint",
                   "r_gripper_r_finger_tip_joint"]
R_GRIPPER_LINKS = ["r_gripper_palm_link", "r_gripper_l_finger_link", "r_gripper_r_finger_link",
                   "r_gripper_l_finger_tip_link", "r_gripper_r_finger_tip_link", "r_gripper_motor_accelerometer_link",
                   "r_gripper_led_frame", "r_gripper_tool_frame", "r_gripper_motor_slider_link",
                   "r_gripper_motor_screw_link", "r_gripper_l_parallel_link", "r_gripper_r_parallel_link"]
TOOL_LINK = "r_gripper_tool_frame"
TORSO_JOINT = "torso_lift_joint"


@lru_cache(maxsize=1)
def _pr2_paths() -> tuple[Path, Path]:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise ModelError("the PR2 model comes from the 'example-robot-data' package: pip install example-robot-data") from None
    for f in dist.files or []:
        s = str(f).replace("\\", "/")
        if s.endswith("robots/pr2_description/urdf/pr2.urdf"):
            urdf = Path(dist.locate_file(f)).resolve()
            share = urdf.parents[4]  # .../share/example-robot-data/robots/pr2_description/urdf/pr2.urdf
            return urdf, share
    raise ModelError("example-robot-data is installed but has no robots/pr2_description/urdf/pr2.urdf")


def pr2_urdf_path() -> Path:
    """Absolute path of the installed PR2 URDF."""
    return _pr2_paths()[0]


def pr2_share_dir() -> Path:
    """The ``share`` folder that resolves the URDF's ``package://example-robot-data/...`` URIs."""
    return _pr2_paths()[1]


def _fix_stl_normals(src: Path, dst: Path) -> None:
    """Binary STL with its facet normals recomputed from the vertices (the PR2's files store zeros,
    which ER_TINY_RENDERER shades black)."""
    data = src.read_bytes()
    n = int(np.frombuffer(data[80:84], dtype="<u4")[0]) if len(data) >= 84 else -1
    if n < 0 or len(data) != 84 + 50 * n:  # ASCII STL: keep as it is
        dst.write_bytes(data)
        return
    dt = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    tri = np.frombuffer(data, dtype=dt, count=n, offset=84).copy()
    v = tri["v"].astype(float)
    nrm = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    tri["n"] = nrm.astype("<f4")
    dst.write_bytes(data[:84] + tri.tobytes())


def pr2_render_urdf() -> Path:
    """A URDF for rendering: the installed one with its STL meshes replaced by normal-fixed copies in the
    user cache (``$XDG_CACHE_HOME/lfd_pr2/pr2_render``). Geometry is identical; made once."""
    src = pr2_urdf_path()
    text = src.read_text()
    tag = hashlib.sha256(text.encode()).hexdigest()[:12]
    root = user_cache_dir(f"pr2_render_{tag}")
    out = root / "pr2_render.urdf"
    if out.exists():
        return out
    share = pr2_share_dir()

    def repl(m: re.Match) -> str:
        rel = m.group(1)
        target = root / rel
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            srcf = share / rel
            if srcf.suffix.lower() == ".stl":
                _fix_stl_normals(srcf, target)
            else:
                target.write_bytes(srcf.read_bytes())
        return f'filename="{target}"'

    atomic_write_text(out, re.sub(r'filename="package://([^"]+)"', repl, text))
    return out


@dataclass(frozen=True)
class ArmLimits:
    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray
    velocity: np.ndarray  # rad/s
    effort: np.ndarray  # N m


class PR2:
    """A PR2 loaded into an explicit PyBullet client.

    Use :meth:`load`. ``self.chain`` is the numpy right-arm chain in ``base_footprint`` coordinates;
    :meth:`fk` / :meth:`ik` work in the world frame (``T_world_tool``).
    """

    def __init__(self, client: int, body: int, T_world_base: np.ndarray, torso_height_m: float):
        self.client = client
        self.body = body
        self.T_world_base = np.array(T_world_base, dtype=float)
        self.T_base_world = inv_pose(self.T_world_base)
        self.torso_height_m = float(torso_height_m)
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"base_link": -1}
        for j in range(pb.getNumJoints(body, physicsClientId=client)):
            info = pb.getJointInfo(body, j, physicsClientId=client)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
        self.link_name = {v: k for k, v in self.link_index.items()}
        self.arm_joints = [self.joint_index[n] for n in R_ARM_JOINTS]
        self.tool_link = self.link_index[TOOL_LINK]
        self.chain: KinematicChain = chain_from_urdf(pr2_urdf_path(), None, TOOL_LINK, R_ARM_JOINTS,
                                                     {TORSO_JOINT: self.torso_height_m})
        c = self.chain
        self.limits = ArmLimits(c.lower.copy(), c.upper.copy(), c.continuous.copy(), c.velocity_limits.copy(),
                                c.effort_limits.copy())
        self._gripper_table: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, client: int, T_world_base: np.ndarray | None = None, torso_height_m: float = 0.2,
             self_collision: bool = True, for_rendering: bool = False) -> "PR2":
        """Load the PR2 with a fixed base at ``T_world_base`` and the torso at ``torso_height_m``
        (0 to 0.31 m); the left arm is parked at its side and the right arm beside the body.
        ``for_rendering`` uses meshes with repaired normals (see :func:`pr2_render_urdf`)."""
        if not 0.0 <= torso_height_m <= 0.31:
            raise ValueError(f"torso_height_m={torso_height_m} outside the PR2's 0..0.31 m")
        T = np.eye(4) if T_world_base is None else np.asarray(T_world_base, dtype=float)
        pb.setAdditionalSearchPath(str(pr2_share_dir()), physicsClientId=client)
        p, q = pq_from_pose(T)
        flags = pb.URDF_USE_SELF_COLLISION if self_collision else 0
        urdf = pr2_render_urdf() if for_rendering else pr2_urdf_path()
        with c_stdout_silenced():
            body = pb.loadURDF(str(urdf), basePosition=p.tolist(), baseOrientation=q.tolist(),
                               useFixedBase=True, flags=flags, physicsClientId=client)
        robot = cls(client, body, T, torso_height_m)
        robot.set_joint(TORSO_JOINT, torso_height_m)
        robot.set_joints(L_ARM_JOINTS, L_ARM_PARKED)
        robot.set_arm(R_ARM_SIDE)
        robot.set_gripper(0.04)
        return robot

    # ------------------------------------------------------------------ joints
    def set_joint(self, name: str, value: float) -> None:
        pb.resetJointState(self.body, self.joint_index[name], float(value), physicsClientId=self.client)

    def set_joints(self, names, values) -> None:
        idx = [self.joint_index[n] for n in names]
        pb.resetJointStatesMultiDof(self.body, idx, [[float(v)] for v in values], physicsClientId=self.client)

    def set_arm(self, q: np.ndarray) -> None:
        """Set the 7 right-arm joints (radians) without physics (one multi-dof call)."""
        pb.resetJointStatesMultiDof(self.body, self.arm_joints, [[float(v)] for v in q], physicsClientId=self.client)

    def get_arm(self) -> np.ndarray:
        return np.array([s[0] for s in pb.getJointStates(self.body, self.arm_joints, physicsClientId=self.client)])

    def finger_angle_for_opening(self, opening_m: float) -> float:
        """Finger joint angle (rad) that leaves ``opening_m`` between the fingertip pads."""
        if self._gripper_table is None:
            angles = np.linspace(0.0, 0.548, 23)
            gaps = []
            l_tip, r_tip = self.link_index["r_gripper_l_finger_tip_link"], self.link_index["r_gripper_r_finger_tip_link"]
            for a in angles:
                self.set_joints(R_FINGER_JOINTS[:2], [a, a])
                self.set_joints(R_FINGER_JOINTS[2:], [a, a])
                cps = pb.getClosestPoints(self.body, self.body, 1.0, l_tip, r_tip, physicsClientId=self.client)
                gaps.append(min(c[8] for c in cps) if cps else np.nan)
            self._gripper_table = (np.array(gaps), angles)
        gaps, angles = self._gripper_table
        ok = np.isfinite(gaps)
        order = np.argsort(gaps[ok])
        return float(np.interp(opening_m, gaps[ok][order], angles[ok][order]))

    def set_gripper(self, opening_m: float) -> None:
        """Open the right gripper so that ``opening_m`` (metres) separates the fingertip pads."""
        a = self.finger_angle_for_opening(opening_m)
        self.set_joints(R_FINGER_JOINTS, [a, a, a, a])

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_world_tool`` for right-arm configuration ``q``."""
        return self.T_world_base @ self.chain.fk(q)

    def ik(self, T_world_tool: np.ndarray, rng: np.random.Generator, q_seed: np.ndarray | None = None,
           cfg: IKConfig = IKConfig()) -> IKResult:
        """IK of the right arm to a world-frame tool pose; see :meth:`KinematicChain.ik`."""
        return self.chain.ik(self.T_base_world @ T_world_tool, rng, q_seed=q_seed, cfg=cfg)

    def ik_or_raise(self, T_world_tool: np.ndarray, rng: np.random.Generator, what: str = "the target pose",
                    q_seed: np.ndarray | None = None, cfg: IKConfig = IKConfig()) -> np.ndarray:
        r = self.ik(T_world_tool, rng, q_seed=q_seed, cfg=cfg)
        if not r.success:
            raise IKError(f"IK failed for {what}: {r.pos_err_m * 100:.1f} cm and {np.degrees(r.rot_err_rad):.1f} deg "
                          f"outside the reach of r_arm ({r.attempts} attempts)")
        return r.q

    def model(self) -> "PR2ArmModel":
        """The right arm as a world-frame ``RobotModel`` (see :mod:`pipeline.planning.problem`)."""
        return PR2ArmModel(self.chain, self.T_world_base)

    def pybullet_tool_pose(self) -> np.ndarray:
        """``T_world_tool`` as PyBullet computes it for the current joint state (for cross-checks)."""
        s = pb.getLinkState(self.body, self.tool_link, computeForwardKinematics=True, physicsClientId=self.client)
        return pose_from_pq(np.array(s[4]), np.array(s[5]))


class PR2ArmModel:
    """World-frame kinematics of the right arm for planners: ``fk``, ``jacobian`` (rows v; w in the world,
    of the tool origin or a point given in tool coordinates), ``joint_origins`` and limits. Pure numpy:
    picklable, no PyBullet client needed."""

    def __init__(self, chain: KinematicChain, T_world_base: np.ndarray):
        self.chain = chain
        self.T_world_base = np.asarray(T_world_base, dtype=float)
        self._R = self.T_world_base[:3, :3]
        self.continuous = chain.continuous
        # continuous joints (forearm and wrist roll) get two turns, so that a planner never meets an artificial
        # limit at +-pi while turning the wrist; the executed joint takes any angle
        self.lower = np.where(chain.continuous, -2 * np.pi, chain.lower)
        self.upper = np.where(chain.continuous, 2 * np.pi, chain.upper)
        self.velocity_limits = chain.velocity_limits

    def fk(self, q: np.ndarray) -> np.ndarray:
        return self.T_world_base @ self.chain.fk(q)

    def jacobian(self, q: np.ndarray, point_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        J, T = self.chain.jacobian(q, point_tool)
        Jw = np.empty_like(J)
        Jw[:3] = self._R @ J[:3]
        Jw[3:] = self._R @ J[3:]
        return Jw, self.T_world_base @ T

    def joint_origins(self, q: np.ndarray) -> np.ndarray:
        _, _, _, ps = self.chain._walk(np.asarray(q, dtype=float), True)
        return ps @ self._R.T + self.T_world_base[:3, 3]
