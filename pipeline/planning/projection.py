"""Projection of a configuration onto TSR constraints on the held object (CBiRRT's constrained step,
Berenson et al. 2009): damped least squares towards the nearest in-bounds pose, iterated."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import make_pose, matrix_to_rotvec, rpy_to_matrix
from pipeline.core.tsr import TSR, TSRSet, closest_rpy

__all__ = ["ProjectionConfig", "nearest_in_bounds", "project"]


@dataclass(frozen=True)
class ProjectionConfig:
    tol: float = 1e-3  # TSR distance (m + rad) accepted as satisfied
    max_iters: int = 50
    damping: float = 0.01
    max_step_rad: float = 0.1


def nearest_in_bounds(tsr: TSR, T: np.ndarray) -> np.ndarray:
    """The pose with T's coordinates moved into the TSR's bounds, the angles taken in the equivalent rpy
    triple closest to the bounds (the same choice as :meth:`TSR.displacement`). For a :class:`TSRSet`, the
    nearest in-bounds pose of its nearest member."""
    if isinstance(tsr, TSRSet):
        tsr = min(tsr.members, key=lambda m: m.distance(T))
    Tw = tsr.to_w(T)
    p = np.clip(Tw[:3, 3], tsr.Bw[:3, 0], tsr.Bw[:3, 1])
    rpy, d = closest_rpy(Tw[:3, :3], tsr.Bw)
    return tsr.T0_w @ make_pose(rpy_to_matrix(rpy - d), p) @ tsr.Tw_e


def project(problem, q: np.ndarray, tsrs, cfg: ProjectionConfig = ProjectionConfig()) -> np.ndarray | None:
    """Move q until the object pose satisfies every TSR in ``tsrs`` (within ``cfg.tol``); None if it does
    not converge or leaves the joint limits. Joint limits are enforced by clipping each step."""
    robot = problem.robot
    q = np.array(q, dtype=float)
    point = problem.T_tool_object[:3, 3]
    lam2 = cfg.damping ** 2
    for _ in range(cfg.max_iters):
        J, T_tool = robot.jacobian(q, point)
        T_obj = T_tool @ problem.T_tool_object
        errs = [(t, t.distance(T_obj)) for t in tsrs]
        worst = max(errs, key=lambda e: e[1], default=(None, 0.0))
        if worst[1] <= cfg.tol:
            return q
        Tn = nearest_in_bounds(worst[0], T_obj)
        e = np.r_[Tn[:3, 3] - T_obj[:3, 3], matrix_to_rotvec(Tn[:3, :3] @ T_obj[:3, :3].T)]
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), e)
        n = np.abs(dq).max()
        if n > cfg.max_step_rad:
            dq *= cfg.max_step_rad / n
        q = np.clip(q + dq, robot.lower, robot.upper)
    J, T_tool = robot.jacobian(q, point)
    T_obj = T_tool @ problem.T_tool_object
    return q if all(t.distance(T_obj) <= cfg.tol for t in tsrs) else None
