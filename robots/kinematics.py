"""Arm kinematics on Pinocchio: FK, frame Jacobians and damped-least-squares IK of one arm of a URDF.

Pinocchio (``pin`` on PyPI) builds the whole robot from the URDF; the joints that are not the arm's are
locked at their held values (``buildReducedModel``), so the model is the arm alone, in the frame of the
URDF's root link. Continuous joints are read as revolute ones (one coordinate, an angle, instead of
Pinocchio's cos/sin pair) and flagged in :attr:`ArmKinematics.continuous`; the IK wraps them to [-pi, pi].

The IK is damped least squares with joint limits and random restarts (Nakamura & Hanafusa 1986; Wampler
1986; Buss, "Introduction to inverse kinematics with Jacobian transpose, pseudoinverse and damped least
squares methods", 2004), with Levenberg-Marquardt damping that grows when a step makes the error worse
and shrinks when it helps.
"""
from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dposv as _posv

from mocap_io.transforms import wrap_to_pi
from pipeline.core.errors import ModelError

__all__ = ["ArmKinematics", "JointLimits", "IKConfig", "IKResult", "revolute_xml"]

log = logging.getLogger(__name__)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_W = np.array([1.0, 1.0, 1.0, 0.01, 0.01, 0.01])  # squared error weights: 1 rad of turn ~ 10 cm


@dataclass(frozen=True)
class IKConfig:
    """Damped-least-squares IK with random restarts. Success: within ``pos_tol_m`` and ``rot_tol_rad`` of
    the target, inside the joint limits."""

    pos_tol_m: float = 1e-3
    rot_tol_rad: float = 1e-2
    max_iters: int = 60
    max_restarts: int = 30
    damping: float = 0.02
    max_step_rad: float = 0.8
    inner_pos_tol_m: float = 1e-5  # iterate to this before declaring convergence
    inner_rot_tol_rad: float = 1e-4
    null_gain: float = 0.0  # > 0: pull towards mid-range in the Jacobian's null space (avoids limits)
    stall_iters: int = 5  # restart when the error shrank by < 2 % over this many iterations
    # a restart starts inside the middle of each joint's range, this share of the range left out at either end
    # (docs/defaults.md)
    restart_margin: float = 0.15


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK call. ``q`` is None on failure; errors are those of the best attempt."""

    q: np.ndarray | None
    pos_err_m: float
    rot_err_rad: float
    attempts: int
    iterations: int
    reason: str = ""

    @property
    def success(self) -> bool:
        return self.q is not None


def revolute_xml(urdf_xml: str) -> tuple[str, set[str]]:
    """The URDF text with every continuous joint made revolute (limits +-4 pi), and the names of those
    joints. Pinocchio gives a continuous joint two coordinates (cos, sin); one angle keeps q of size dof."""
    cont = set(re.findall(r'<joint\s+name="([^"]+)"\s+type="continuous"', urdf_xml))
    cont |= set(re.findall(r'<joint\s+type="continuous"\s+name="([^"]+)"', urdf_xml))

    def fix(m: re.Match) -> str:
        return m.group(0).replace('type="continuous"', 'type="revolute"')

    out = re.sub(r'<joint\b[^>]*type="continuous"[^>]*>', fix, urdf_xml)
    return out, cont


def _dls_step(J: np.ndarray, e: np.ndarray, lam2: float) -> np.ndarray:
    """The damped least-squares step J^T (J J^T + lam2 I)^-1 e (Cholesky; least squares if singular)."""
    A = J @ J.T
    A.flat[::7] += lam2
    _, x, info = _posv(A, e)
    return J.T @ (x if info == 0 else np.linalg.lstsq(A, e, rcond=None)[0])


class JointLimits:
    """Joint-limit helpers over ``lower``, ``upper`` and ``continuous`` (continuous joints wrap to [-pi, pi]),
    and the pose error that IK descends."""

    lower: np.ndarray
    upper: np.ndarray
    continuous: np.ndarray

    def random_q(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(self.lower, self.upper)

    def clip(self, q: np.ndarray) -> np.ndarray:
        q = np.where(self.continuous, wrap_to_pi(q), q)
        return np.clip(q, self.lower, self.upper)

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        nc = ~self.continuous
        return bool(np.all(q[nc] >= self.lower[nc] - tol) and np.all(q[nc] <= self.upper[nc] + tol))

    @staticmethod
    def pose_error(T_target: np.ndarray, T: np.ndarray) -> np.ndarray:
        """6-vector (dp; rotvec) that takes T to T_target, both in the root frame."""
        e = np.empty(6)
        e[:3] = T_target[:3, 3] - T[:3, 3]
        e[3:] = pin.log3(T_target[:3, :3] @ T[:3, :3].T)
        return e


class ArmKinematics(JointLimits):
    """One arm of a URDF on Pinocchio, in the frame of the URDF's root link.

    ``tool_link`` is a link (or frame) of the URDF, ``T_link_tool`` the tool frame in it; ``arm_joints`` the
    moving joints, root to tip; ``fixed_values`` the values of other joints (the rest are held at 0).
    Raises :class:`~pipeline.core.errors.ModelError` naming the frame or joint that is missing or off the chain.
    Picklable (rebuilt from its arguments), so planners can send it to worker processes.
    """

    def __init__(self, urdf_xml: str, tool_link: str, arm_joints: Sequence[str],
                 fixed_values: Mapping[str, float] | None = None, T_link_tool: np.ndarray | None = None,
                 source: str = "the URDF"):
        self._args = (urdf_xml, tool_link, list(arm_joints), dict(fixed_values or {}),
                      None if T_link_tool is None else np.array(T_link_tool, dtype=float), source)
        self._build(*self._args)

    def __getstate__(self):
        return self._args

    def __setstate__(self, args):
        self._args = args
        self._build(*args)

    def _build(self, urdf_xml, tool_link, arm_joints, fixed_values, T_link_tool, source) -> None:
        xml, cont = revolute_xml(urdf_xml)
        try:
            full = pin.buildModelFromXML(xml)
        except Exception as exc:  # pinocchio raises its own C++ errors
            raise ModelError(f"{source}: Pinocchio cannot read it: {exc}") from None
        if not full.existFrame(tool_link):
            raise ModelError(f"{source}: no link or frame {tool_link!r} for the tool")
        for j in list(arm_joints) + list(fixed_values):
            if not full.existJointName(j):
                raise ModelError(f"{source}: no joint {j!r}")
        tool_parent = full.frames[full.getFrameId(tool_link)].parentJoint
        on_chain = set()
        k = tool_parent
        while k > 0:
            on_chain.add(full.names[k])
            k = full.parents[k]
        for j in arm_joints:
            if j not in on_chain:
                raise ModelError(f"{source}: joint {j!r} is not on the chain from the root to {tool_link!r}")
        T_off = np.eye(4) if T_link_tool is None else np.asarray(T_link_tool, dtype=float)
        link_frame = full.frames[full.getFrameId(tool_link)]
        # the tool frame as an operational frame of the model: FK and Jacobians of it run in C++
        full.addFrame(pin.Frame("lfd_tool", link_frame.parentJoint, full.getFrameId(tool_link),
                                link_frame.placement * pin.SE3(T_off[:3, :3], T_off[:3, 3]), pin.FrameType.OP_FRAME))
        q_ref = pin.neutral(full)
        for j, v in fixed_values.items():
            jid = full.getJointId(j)
            if full.joints[jid].nq != 1:
                raise ModelError(f"{source}: joint {j!r} has {full.joints[jid].nq} coordinates; only 1-dof joints can be held")
            q_ref[full.joints[jid].idx_q] = float(v)
        keep = set(arm_joints)
        lock = [j for j in range(1, full.njoints) if full.names[j] not in keep]
        self.model = pin.buildReducedModel(full, lock, q_ref)
        self.data = self.model.createData()
        m = self.model
        order = [m.getJointId(j) for j in arm_joints]
        if order != sorted(order) or [m.joints[i].idx_q for i in order] != list(range(len(order))):
            raise ModelError(f"{source}: the arm joints must be listed from the root to the tool, in the URDF's order")
        self.joint_ids = order
        self.names = list(arm_joints)
        self.tool_frame_id = m.getFrameId("lfd_tool")
        self.T_link_tool = T_off
        self.continuous = np.array([j in cont for j in arm_joints])
        lo, hi = np.array(m.lowerPositionLimit), np.array(m.upperPositionLimit)
        self.lower = np.where(self.continuous, -np.pi, lo)
        self.upper = np.where(self.continuous, np.pi, hi)
        self.velocity_limits = np.array(m.velocityLimit, dtype=float)
        self.effort_limits = np.array(m.effortLimit, dtype=float)

    # ------------------------------------------------------------------ queries
    @property
    def dof(self) -> int:
        return len(self.names)

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``T_root_tool`` (4x4) at configuration ``q``."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, np.asarray(q, dtype=float))
        return pin.updateFramePlacement(m, d, self.tool_frame_id).homogeneous

    def jacobian(self, q: np.ndarray, point_tool: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Geometric Jacobian (6, dof) in the root frame, rows (v; w), of the tool origin or of a point given
        in tool coordinates. Returns (J, T_root_tool)."""
        m, d = self.model, self.data
        J = pin.computeFrameJacobian(m, d, np.asarray(q, dtype=float), self.tool_frame_id, _LWA)
        T = pin.updateFramePlacement(m, d, self.tool_frame_id).homogeneous
        if point_tool is None:
            return J, T
        r = T[:3, :3] @ np.asarray(point_tool, dtype=float)  # the point from the tool origin: v_p = v - r x w
        w = J[3:]
        J[0] += r[2] * w[1] - r[1] * w[2]
        J[1] += r[0] * w[2] - r[2] * w[0]
        J[2] += r[1] * w[0] - r[0] * w[1]
        return J, T

    def joint_origins(self, q: np.ndarray) -> np.ndarray:
        """(dof, 3) origins of the arm joints in the root frame."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array([self.data.oMi[j].translation for j in self.joint_ids])


    # ------------------------------------------------------------------ IK
    def _error(self, T_target: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(J, e, cost) at q: the tool Jacobian, the pose error towards ``T_target`` and its weighted square."""
        J, T = self.jacobian(q)
        e = np.empty(6)
        e[:3] = T_target[:3, 3] - T[:3, 3]
        e[3:] = pin.log3(T_target[:3, :3] @ T[:3, :3].T)
        return J, e, float(e @ (_W * e))

    def _solve(self, T_target: np.ndarray, q: np.ndarray, cfg: IKConfig) -> tuple[np.ndarray, int]:
        """One damped-least-squares descent from ``q``, with Levenberg-Marquardt damping; returns (q, iters)."""
        lam2 = cfg.damping ** 2
        lo, hi, cont = self.lower, self.upper, self.continuous
        wrap = bool(cont.any())
        J, e, cost = self._error(T_target, q)
        hist = []
        it = 0
        while it < cfg.max_iters:
            it += 1
            ep, er = np.sqrt(e[:3] @ e[:3]), np.sqrt(e[3:] @ e[3:])
            if ep < cfg.inner_pos_tol_m and er < cfg.inner_rot_tol_rad:
                break
            hist.append(ep + 0.1 * er)
            if (len(hist) > cfg.stall_iters and hist[-1] > 0.98 * hist[-1 - cfg.stall_iters]
                    and (ep > cfg.pos_tol_m or er > cfg.rot_tol_rad)):
                break  # stuck (a joint limit or a local minimum): restart
            dq = _dls_step(J, e, lam2)
            blocked = ((q <= lo) & (dq < 0)) | ((q >= hi) & (dq > 0))
            if blocked.any():  # a joint pushed against its limit: solve again without it (active set)
                Jf = J.copy()
                Jf[:, blocked] = 0.0
                dq = _dls_step(Jf, e, lam2)
            if cfg.null_gain > 0.0:  # exact null-space projector, so the task error is untouched
                mid = np.where(cont, q, (lo + hi) / 2)
                Jp = np.linalg.pinv(J)
                dq += cfg.null_gain * (mid - q - Jp @ (J @ (mid - q)))
            n = np.sqrt(dq @ dq)
            if n > cfg.max_step_rad:
                dq *= cfg.max_step_rad / n
            q_new = q + dq
            if wrap:
                q_new[cont] = (q_new[cont] + np.pi) % (2 * np.pi) - np.pi
            q_new = np.minimum(np.maximum(q_new, lo), hi)
            J_new, e_new, cost_new = self._error(T_target, q_new)
            if cost_new < cost or lam2 > 1.0:  # Levenberg-Marquardt: keep the step, trust the model more
                q, J, e, cost = q_new, J_new, e_new, cost_new
                lam2 = max(lam2 * 0.3, 1e-8)
            else:  # the step made it worse: damp more and try again from the same q
                lam2 *= 10.0
        return q, it

    def ik(self, T_root_target: np.ndarray, rng: np.random.Generator, q_seed: np.ndarray | None = None,
           cfg: IKConfig = IKConfig()) -> IKResult:
        """IK to a 4x4 tool pose in the root frame. Attempt 0 starts at ``q_seed`` (if given), later attempts
        at uniform random configurations. Joint limits are enforced by clipping every step; success means
        within ``cfg.pos_tol_m`` and ``cfg.rot_tol_rad``."""
        T_root_target = np.asarray(T_root_target, dtype=float)
        best = (np.inf, np.inf)
        iters_total = 0
        for attempt in range(cfg.max_restarts + 1):
            if attempt == 0 and q_seed is not None:
                start = self.clip(np.array(q_seed, dtype=float))
            else:
                m = cfg.restart_margin * (self.upper - self.lower)
                start = rng.uniform(self.lower + m, self.upper - m)
            q, it = self._solve(T_root_target, start, cfg)
            iters_total += it
            e = self.pose_error(T_root_target, self.fk(q))
            ep, er = float(np.linalg.norm(e[:3])), float(np.linalg.norm(e[3:]))
            if ep <= cfg.pos_tol_m and er <= cfg.rot_tol_rad and self.within_limits(q):
                return IKResult(q=q, pos_err_m=ep, rot_err_rad=er, attempts=attempt + 1, iterations=iters_total)
            if ep + 0.1 * er < best[0] + 0.1 * best[1]:
                best = (ep, er)
        ep, er = best
        return IKResult(q=None, pos_err_m=ep, rot_err_rad=er, attempts=cfg.max_restarts + 1, iterations=iters_total,
                        reason=f"no solution within {cfg.pos_tol_m * 1e3:.1f} mm / {cfg.rot_tol_rad:.3f} rad after "
                               f"{cfg.max_restarts + 1} attempts: best is {ep * 100:.1f} cm and "
                               f"{np.degrees(er):.1f} deg away")
