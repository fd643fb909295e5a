"""The hand-written numpy serial chain the product used before Pinocchio, kept as the IK benchmark's
baseline (:mod:`pipeline.benchmarks.ik`): FK, geometric Jacobian, damped-least-squares IK, parsed from a URDF.

Independent of PyBullet, so planners and tests can use it (and a tiny analytic robot) freely. The chain
frame is the URDF's root link (for the PR2, ``base_link``); a fixed value is used for joints that are not
in the planning group (the PR2's torso lift).
"""
from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mocap_io.transforms import axis_angle_matrices, rpy_to_matrix
from robots.kinematics import IKConfig, IKResult, JointLimits

__all__ = ["JointSpec", "KinematicChain", "CHAIN_IK", "chain_from_urdf", "urdf_root_link"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint on the chain. Limits in radians (revolute) or metres (prismatic)."""

    name: str
    type: str  # "revolute" | "continuous" | "prismatic" | "fixed"
    T_parent_joint: np.ndarray  # 4x4 origin
    axis: np.ndarray  # (3,) unit axis in the joint frame
    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    effort: float = np.inf


def _origin(el) -> np.ndarray:
    T = np.eye(4)
    o = el.find("origin")
    if o is not None:
        xyz = [float(v) for v in o.get("xyz", "0 0 0").split()]
        rpy = [float(v) for v in o.get("rpy", "0 0 0").split()]
        T[:3, :3] = rpy_to_matrix(np.array(rpy))
        T[:3, 3] = xyz
    return T


#: the numpy chain's own IK settings, as it ran in the product (the new IK's defaults differ)
CHAIN_IK = IKConfig(max_iters=100, max_step_rad=0.4, stall_iters=10, restart_margin=0.0)


@dataclass
class KinematicChain(JointLimits):
    """A serial chain from ``root`` to ``tip``. Active joints are the movable joints in ``active``;
    other movable joints are held at ``fixed_values`` (e.g. the torso height)."""

    root: str
    tip: str
    joints: list[JointSpec]
    active: list[str]
    fixed_values: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = [j.name for j in self.joints]
        for a in self.active:
            if a not in names:
                raise ValueError(f"joint {a!r} is not on the chain {self.root} -> {self.tip}")
        self._active_idx = [names.index(a) for a in self.active]
        self._compile()

    def _compile(self) -> None:
        """Fold fixed and held joints into constant transforms between active joints."""
        segs: list[np.ndarray] = []
        T = np.eye(4)
        for j in self.joints:
            T = T @ j.T_parent_joint
            if j.name in self.active:
                segs.append(T)
                T = np.eye(4)
            elif j.type in ("revolute", "continuous"):
                R = np.eye(4)
                R[:3, :3] = axis_angle_matrices(np.asarray(j.axis, dtype=float)[None], np.array([self.fixed_values.get(j.name, 0.0)]))[0]
                T = T @ R
            elif j.type == "prismatic":
                P = np.eye(4)
                P[:3, 3] = j.axis * self.fixed_values.get(j.name, 0.0)
                T = T @ P
        segs.append(T)
        self._segs = segs
        act = [self.joints[i] for i in self._active_idx]
        self._axes = [j.axis for j in act]
        self._axes_arr = np.array(self._axes).reshape(-1, 3)
        self._types = [j.type for j in act]
        self._prismatic = np.array([t == "prismatic" for t in self._types], dtype=bool)
        a = self._axes_arr
        Kx = np.zeros((len(a), 3, 3))  # cross-product matrices [a]x and outer products a a^T (Rodrigues)
        Kx[:, 0, 1], Kx[:, 0, 2], Kx[:, 1, 2] = -a[:, 2], a[:, 1], -a[:, 0]
        Kx[:, 1, 0], Kx[:, 2, 0], Kx[:, 2, 1] = a[:, 2], -a[:, 1], a[:, 0]
        self._Kx, self._aaT = Kx, np.einsum("ki,kj->kij", a, a)
        self._segR = [S[:3, :3].copy() for S in segs]
        self._segp = [S[:3, 3].copy() for S in segs]
        self.lower = np.array([j.lower if j.type != "continuous" else -np.pi for j in act])
        self.upper = np.array([j.upper if j.type != "continuous" else np.pi for j in act])
        self.continuous = np.array([j.type == "continuous" for j in act])
        self.velocity_limits = np.array([j.velocity for j in act])
        self.effort_limits = np.array([j.effort for j in act])

    @property
    def dof(self) -> int:
        return len(self.active)

    def _joint_rots(self, q: np.ndarray) -> np.ndarray:
        """(dof, 3, 3) rotations of every joint at q, at once (Rodrigues; prismatic rows unused)."""
        c, s = np.cos(q), np.sin(q)
        R = self._aaT * (1.0 - c)[:, None, None] + self._Kx * s[:, None, None]
        R[:, 0, 0] += c
        R[:, 1, 1] += c
        R[:, 2, 2] += c
        return R

    def _walk(self, q: np.ndarray, keep: bool):
        R = self._segR[0].copy()
        p = self._segp[0].copy()
        Rs = np.empty((self.dof, 3, 3)) if keep else None
        ps = np.empty((self.dof, 3)) if keep else None
        Rj = self._joint_rots(np.asarray(q, dtype=float))
        for k in range(self.dof):
            if self._types[k] == "prismatic":
                p = p + R @ (self._axes[k] * q[k])
            else:
                R = R @ Rj[k]
            if keep:
                Rs[k] = R
                ps[k] = p
            p = p + R @ self._segp[k + 1]
            R = R @ self._segR[k + 1]
        return R, p, Rs, ps

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Pose of the tip in the root frame, ``T_root_tip`` (4x4)."""
        R, p, _, _ = self._walk(q, False)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        return T

    def jacobian(self, q: np.ndarray, point_tip: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Geometric Jacobian (6, dof) in the root frame, rows (v; w), of the tip origin or of a point
        given in tip coordinates. Returns (J, T_root_tip)."""
        R, p, Rs, ps = self._walk(q, True)
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p
        pt = p if point_tip is None else R @ point_tip + p
        a = np.einsum("kij,kj->ki", Rs, self._axes_arr)  # joint axes in the root frame
        d = pt - ps
        J = np.empty((6, self.dof))
        J[0] = a[:, 1] * d[:, 2] - a[:, 2] * d[:, 1]
        J[1] = a[:, 2] * d[:, 0] - a[:, 0] * d[:, 2]
        J[2] = a[:, 0] * d[:, 1] - a[:, 1] * d[:, 0]
        J[3:] = a.T
        pri = self._prismatic
        if np.any(pri):
            J[:3, pri] = a[pri].T
            J[3:, pri] = 0.0
        return J, T

    def ik(self, T_root_target: np.ndarray, rng: np.random.Generator, q_seed: np.ndarray | None = None,
           cfg: IKConfig = CHAIN_IK) -> IKResult:
        """IK to a 4x4 tip pose in the root frame. Attempt 0 starts at ``q_seed`` (if given), later
        attempts at uniform random configurations. Joint limits are enforced by clipping every step;
        success means within ``cfg.pos_tol_m`` and ``cfg.rot_tol_rad``."""
        best = (np.inf, np.inf, None)
        iters_total = 0
        lam2 = cfg.damping ** 2
        for attempt in range(cfg.max_restarts + 1):
            q = self.clip(np.array(q_seed, dtype=float)) if (attempt == 0 and q_seed is not None) else self.random_q(rng)
            hist = []
            for it in range(cfg.max_iters):
                iters_total += 1
                J, T = self.jacobian(q)
                e = self.pose_error(T_root_target, T)
                ep, er = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
                if ep < cfg.inner_pos_tol_m and er < cfg.inner_rot_tol_rad:
                    break
                hist.append(ep + 0.1 * er)
                if (it >= cfg.stall_iters and hist[-1] > 0.98 * hist[-1 - cfg.stall_iters]
                        and (ep > cfg.pos_tol_m or er > cfg.rot_tol_rad)):
                    break  # stuck (joint limit or local minimum): restart
                A = J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(6))
                dq = A @ e
                if cfg.null_gain > 0.0:  # exact null-space projector, so the task error is untouched
                    mid = np.where(self.continuous, q, (self.lower + self.upper) / 2)
                    Jp = np.linalg.pinv(J)
                    dq += cfg.null_gain * (mid - q - Jp @ (J @ (mid - q)))
                n = np.linalg.norm(dq)
                if n > cfg.max_step_rad:
                    dq *= cfg.max_step_rad / n
                q = self.clip(q + dq)
            T = self.fk(q)
            e = self.pose_error(T_root_target, T)
            ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if ep <= cfg.pos_tol_m and er <= cfg.rot_tol_rad and self.within_limits(q):
                return IKResult(q=q, pos_err_m=ep, rot_err_rad=er, attempts=attempt + 1, iterations=iters_total)
            if ep + 0.1 * er < best[0] + 0.1 * best[1]:
                best = (ep, er, q)
        ep, er, _ = best
        return IKResult(q=None, pos_err_m=ep, rot_err_rad=er, attempts=cfg.max_restarts + 1, iterations=iters_total,
                        reason=f"no solution within {cfg.pos_tol_m * 1e3:.1f} mm / {cfg.rot_tol_rad:.3f} rad after "
                               f"{cfg.max_restarts + 1} attempts: best is {ep * 100:.1f} cm and "
                               f"{np.degrees(er):.1f} deg away")


def urdf_root_link(urdf_path: Path | str) -> str:
    """The URDF's root link (never a joint's child): PyBullet's base frame for this model."""
    root = ET.parse(str(urdf_path)).getroot()
    children = {j.find("child").get("link") for j in root.findall("joint")}
    roots = [l.get("name") for l in root.findall("link") if l.get("name") not in children]
    if len(roots) != 1:
        raise ValueError(f"{urdf_path}: expected one root link, found {roots}")
    return roots[0]


def chain_from_urdf(urdf_path: Path | str, root: str | None, tip: str, active: list[str],
                    fixed_values: dict[str, float] | None = None) -> KinematicChain:
    """Parse the joints between links ``root`` (None: the URDF's root link) and ``tip`` from a URDF file."""
    tree = ET.parse(str(urdf_path))
    if root is None:
        root = urdf_root_link(urdf_path)
    by_child = {}
    for j in tree.getroot().findall("joint"):  # not <transmission><joint>
        by_child[j.find("child").get("link")] = j
    chain = []
    link = tip
    while link != root:
        if link not in by_child:
            raise ValueError(f"{urdf_path}: no joint chain from {root!r} to {tip!r} (stuck at {link!r})")
        j = by_child[link]
        lim = j.find("limit")
        ax = j.find("axis")
        axis = np.array([float(v) for v in (ax.get("xyz") if ax is not None else "1 0 0").split()])
        axis = axis / np.linalg.norm(axis)
        jt = j.get("type")
        lower = float(lim.get("lower", "-inf")) if (lim is not None and jt != "continuous") else -np.inf
        upper = float(lim.get("upper", "inf")) if (lim is not None and jt != "continuous") else np.inf
        chain.append(JointSpec(
            name=j.get("name"), type=jt, T_parent_joint=_origin(j), axis=axis, lower=lower, upper=upper,
            velocity=float(lim.get("velocity", "inf")) if lim is not None else np.inf,
            effort=float(lim.get("effort", "inf")) if lim is not None else np.inf))
        link = j.find("parent").get("link")
    chain.reverse()
    return KinematicChain(root=root, tip=tip, joints=chain, active=list(active), fixed_values=dict(fixed_values or {}))
