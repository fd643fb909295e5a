"""Independent path validation and edge resolution.

Between two checked configurations no point of the held object may move more than half the tightest
clearance. A per-joint lever-arm bound gives the number of checks: joint i turning by dq_i moves any object
point by at most |dq_i| * r_i, r_i being the distance from joint i's axis origin to the object's origin plus
the object's radius (an upper bound on the distance from the axis to any object point)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mocap_io.transforms import rotation_angle
from pipeline.planning.problem import PlanningProblem, object_pose

__all__ = ["lever_arms", "motion_bounds", "EdgeEnd", "EdgeEnds", "edge_steps", "ValidationReport", "validate_path"]


LINK_REACH_M = 0.10  # the gripper's points lie within this of the tool frame, beyond the joint-tool distance


def lever_arms(problem: PlanningProblem, q: np.ndarray) -> np.ndarray:
    """(dof,) upper bounds on the distance from each joint's origin at q to any point of the held object
    (its origin's distance plus its radius) or of the links downstream of the joint (the tool's distance
    plus :data:`LINK_REACH_M`), in metres."""
    T_tool = problem.robot.fk(q)
    o = (T_tool @ problem.T_tool_object)[:3, 3]
    J = problem.robot.joint_origins(q)
    r_obj = np.linalg.norm(J - o, axis=1) + problem.object_radius_m
    r_link = np.linalg.norm(J - T_tool[:3, 3], axis=1) + LINK_REACH_M
    return np.maximum(r_obj, r_link)


def motion_bounds(problem: PlanningProblem, q0: np.ndarray, q1: np.ndarray, ends=None) -> tuple[float, float]:
    """(object, all) upper bounds (m per unit of the edge parameter) on the speed along the straight joint
    edge q0 -> q1 of the held object's points and of every moving point (object, gripper within
    :data:`LINK_REACH_M` of the tool). Each is the smaller of

    - the per-joint lever-arm bound: sum |dq_i| r_i, the lever arms taken as the larger of the two ends
      plus the motion itself (a joint's origin moves too), so it holds along the whole edge; and
    - the two-ended Jacobian bound: the speed at either end (|J_v d| + |J_w d| rho) plus K, a bound on the
      change of that speed along the edge (sum_i sum_j>=i |dq_i| |dq_j| r), so the speed anywhere is at
      most (speed(0) + speed(1) + K) / 2. It is much tighter on the short steps inside a passage.

    ``ends(q) -> EdgeEnd`` gives each end's lever arms and Jacobian (:class:`EdgeEnds` keeps the last few,
    for a planner whose consecutive edges share an end); default: computed here.
    """
    end = EdgeEnd if ends is None else ends
    d = np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float)
    dq = np.abs(d)
    e0, e1 = end(problem, q0), end(problem, q1)
    r = np.maximum(e0.lever_arms, e1.lever_arms)
    r = r + np.sum(dq * r)  # joints upstream move the downstream axes while the edge is traversed
    m_lever = float(np.sum(dq * r))
    if m_lever <= 4e-4:  # a short edge: the Jacobians would cost more than they save
        return m_lever, m_lever
    p = problem.T_tool_object[:3, 3]
    rho = max(problem.object_radius_m, float(np.linalg.norm(p)) + LINK_REACH_M)
    speeds, speeds_obj = [], []
    for e in (e0, e1):
        J = e.jacobian()
        v, w = float(np.linalg.norm(J[:3] @ d)), float(np.linalg.norm(J[3:] @ d))
        speeds.append(v + w * rho)
        speeds_obj.append(v + w * problem.object_radius_m)
    cum = np.cumsum(dq[::-1])[::-1]  # sum over j >= i of |dq_j|
    K = float(np.sum(dq * cum * r) * 2.0)
    m_all = min(m_lever, 0.5 * (speeds[0] + speeds[1] + K))
    return min(m_all, 0.5 * (speeds_obj[0] + speeds_obj[1] + K)), m_all


class EdgeEnd:
    """One end of an edge for :func:`motion_bounds`: the lever arms at q, and the Jacobian of the held
    object's origin at q, computed when first asked."""

    __slots__ = ("problem", "q", "lever_arms", "_J")

    def __init__(self, problem: PlanningProblem, q: np.ndarray):
        self.problem, self.q = problem, np.asarray(q, dtype=float)
        self.lever_arms = lever_arms(problem, self.q)
        self._J = None

    def jacobian(self) -> np.ndarray:
        if self._J is None:
            self._J = self.problem.robot.jacobian(self.q, self.problem.T_tool_object[:3, 3])[0]
        return self._J


class EdgeEnds:
    """The last ``size`` edge ends by configuration (their bytes): a planner's extension checks edges
    q_k -> q_k+1 -> q_k+2 ..., each end twice. The same values as computing them each time."""

    def __init__(self, size: int = 4):
        self.size = size
        self._ends: dict = {}

    def __call__(self, problem: PlanningProblem, q: np.ndarray) -> EdgeEnd:
        q = np.asarray(q, dtype=float)
        key = q.tobytes()
        e = self._ends.get(key)
        if e is None or e.problem is not problem:
            if len(self._ends) >= self.size:
                self._ends.pop(next(iter(self._ends)))
            e = self._ends[key] = EdgeEnd(problem, q)
        return e


def edge_steps(problem: PlanningProblem, q0: np.ndarray, q1: np.ndarray, resolution_m: float) -> int:
    """Number of equal steps along q0 -> q1 such that no point of the object or the gripper moves more
    than ``resolution_m`` per step (:func:`motion_bounds`)."""
    return max(1, int(np.ceil(motion_bounds(problem, q0, q1)[1] / resolution_m)))


@dataclass(frozen=True)
class ValidationReport:
    ok: bool
    reason: str = ""
    n_checks: int = 0
    worst_constraint: float = 0.0
    first_bad_index: int | None = None
    details: dict = field(default_factory=dict)


def validate_path(problem: PlanningProblem, path: np.ndarray, constraints=None, requirement=None,
                  start_tol_m: float = 1e-3, start_tol_rad: float = 1e-2, edge_constraints=None) -> ValidationReport:
    """Re-check a joint path (N, dof) densely and independently of the planner: joint limits, collisions
    at a resolution of half the clearance (every arm and object point, by the lever-arm bound), every
    constraint TSR at every check (``edge_constraints``: one tuple per edge, the constraints that edge was
    planned with; else ``constraints``, default the problem's), the task's own hard requirement
    (``requirement(T_world_object) -> bool``, default the problem's), and start/goal reached."""
    path = np.asarray(path, dtype=float)
    cons = problem.constraints if constraints is None else constraints
    if requirement is None:
        requirement = problem.requirement
    if edge_constraints is not None and len(edge_constraints) != len(path) - 1:
        raise ValueError(f"edge_constraints has {len(edge_constraints)} entries for {len(path) - 1} edges")
    R = problem.robot
    if path.ndim != 2 or len(path) < 2:
        return ValidationReport(False, "the path needs at least two configurations")
    nc = ~np.asarray(R.continuous, dtype=bool)
    bad = np.flatnonzero(np.any((path[:, nc] < R.lower[nc] - 1e-9) | (path[:, nc] > R.upper[nc] + 1e-9), axis=1))
    if len(bad):
        return ValidationReport(False, f"configuration {int(bad[0])} is outside the joint limits", first_bad_index=int(bad[0]))

    def pose_err(qa, qb):
        Ta, Tb = object_pose(problem, qa), object_pose(problem, qb)
        return np.linalg.norm(Ta[:3, 3] - Tb[:3, 3]), float(rotation_angle(Ta[:3, :3].T @ Tb[:3, :3]))

    dp, dr = pose_err(path[0], problem.q_start)
    if dp > start_tol_m or dr > start_tol_rad:
        return ValidationReport(False, f"the path does not start at the start pose ({dp * 1000:.1f} mm, {np.degrees(dr):.2f} deg)")
    gp = min((pose_err(path[-1], g) for g in problem.q_goals), key=lambda e: e[0] + e[1])
    if gp[0] > start_tol_m or gp[1] > start_tol_rad:
        return ValidationReport(False, f"the path does not end at a goal pose ({gp[0] * 1000:.1f} mm, {np.degrees(gp[1]):.2f} deg)")
    res = problem.clearance_m / 2
    n_checks, worst = 0, 0.0
    for i in range(len(path) - 1):
        if edge_constraints is not None:
            cons = edge_constraints[i]
        n = edge_steps(problem, path[i], path[i + 1], res)
        for k in range(n + (1 if i == len(path) - 2 else 0)):
            q = path[i] + (path[i + 1] - path[i]) * (k / n)
            n_checks += 1
            if problem.checker.in_collision(q):
                return ValidationReport(False, f"collision on edge {i} at {k}/{n}", n_checks, worst, i)
            T = object_pose(problem, q)
            for t in cons:
                d = t.distance(T)
                worst = max(worst, d)
                if d > problem.constraint_tol:
                    return ValidationReport(False, f"constraint violated by {d:.4f} on edge {i} at {k}/{n}", n_checks,
                                            worst, i)
            if requirement is not None and not requirement(T):
                return ValidationReport(False, f"the task's requirement fails on edge {i} at {k}/{n}", n_checks, worst, i)
    return ValidationReport(True, "", n_checks, worst)
