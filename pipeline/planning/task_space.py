"""Task-space extension for the guiding TSRs' narrow stages.

Inside a millimetre passage a joint-space step of CBiRRT (0.1 rad) moves the object by centimetres along a
curve, and the straight joint line between two projected nodes leaves the TSR by more than the clearance.
Here the tree grows in the object's pose space instead: random object poses are sampled in the stage's
guiding region, the nearest node (position, plus rotation weighted by the object's radius) steps toward
them along the SE(3) geodesic by at most ``step_m`` / ``step_rot_rad``, and each step is followed by
damped-least-squares Jacobian steps (with a null-space pull toward a target configuration when connecting
two trees), the projection onto the stage's constraints, and the edge check. This is CBiRRT's constrained
extension with the step taken in the task space, where the passage is straight.
"""
from __future__ import annotations

import time

import numpy as np

from mocap_io.transforms import matrix_to_rotvec, rotvec_to_matrix
from pipeline.planning.cbirrt import CBiRRTConfig, Tree, grow_goals
from pipeline.planning.edges import EdgeChecker
from pipeline.planning.problem import PlanningProblem, joint_delta, unwrap_path
from pipeline.planning.projection import project

__all__ = ["PoseTree", "ts_extend", "connect_trees_ts"]


class PoseTree(Tree):
    """A :class:`Tree` that also keeps each node's object pose (for task-space nearest neighbours)."""

    def __init__(self, problem: PlanningProblem, roots):
        self.problem = problem
        self.P, self.R = [], []
        self._cache = None
        super().__init__(roots)

    def add(self, q, parent, T=None) -> int:
        if T is None:
            T = self.problem.robot.fk(q) @ self.problem.T_tool_object
        self.P.append(T[:3, 3].copy())
        self.R.append(T[:3, :3].copy())
        return super().add(q, parent)

    def pose(self, i) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R[i], self.P[i]
        return T

    def nearest_pose(self, T: np.ndarray, w_rot_m: float, q: np.ndarray | None = None, w_q_m: float = 0.0) -> int:
        """The node nearest to object pose T: position (m) + ``w_rot_m`` x rotation angle; with ``q``, plus
        ``w_q_m`` x the joint-space distance to q (rad), so that a node holding the object the same way
        but with the arm in another posture (a swing of the elbow) counts as farther."""
        n = len(self.Q)
        if self._cache is None or len(self._cache[0]) != n:
            self._cache = (np.array(self.P), np.array(self.R), np.array(self.Q))
        P, R, Q = self._cache
        dp = np.linalg.norm(P - T[:3, 3], axis=1)
        c = (np.einsum("nij,ij->n", R, T[:3, :3]) - 1.0) / 2.0
        ang = np.arccos(np.clip(c, -1.0, 1.0))
        d = dp + w_rot_m * ang
        if q is not None and w_q_m > 0:
            d = d + w_q_m * np.linalg.norm(joint_delta(self.problem.robot, q, Q), axis=1)
        return int(np.argmin(d))


def _pose_error(T_from: np.ndarray, T_to: np.ndarray) -> np.ndarray:
    return np.r_[T_to[:3, 3] - T_from[:3, 3], matrix_to_rotvec(T_to[:3, :3] @ T_from[:3, :3].T)]


def _keeps(problem: PlanningProblem, q0: np.ndarray, q1: np.ndarray, cons: tuple, n: int = 7) -> bool:
    """The straight joint line q0 -> q1 stays within half the constraint tolerance (checked at n points)."""
    if not cons:
        return True
    lim = 0.5 * problem.constraint_tol
    for s in np.linspace(0, 1, n + 2)[1:-1]:
        T = problem.robot.fk(q0 + (q1 - q0) * s) @ problem.T_tool_object
        if any(c.distance(T) > lim for c in cons):
            return False
    return True


def _ts_step(R, q: np.ndarray, point: np.ndarray, e_step: np.ndarray, q_target: np.ndarray | None,
             lam2: float) -> np.ndarray:
    """One damped-least-squares step of the tool point toward the object-pose error ``e_step`` (6,), with a
    null-space pull toward ``q_target`` when given; joint steps of at most 0.1 rad, inside the limits."""
    J, _ = R.jacobian(q, point)
    JJ = J @ J.T + lam2 * np.eye(6)
    dq = J.T @ np.linalg.solve(JJ, e_step)
    if q_target is not None:
        # null-space pull toward the target configuration
        dn = (q_target - q) * 0.5
        dq = dq + dn - J.T @ np.linalg.solve(JJ, J @ dn)
    m = np.abs(dq).max()
    if m > 0.1:
        dq *= 0.1 / m
    return np.clip(q + dq, R.lower, R.upper)


def ts_extend(problem: PlanningProblem, edges: EdgeChecker, tree: PoseTree, i: int, T_target: np.ndarray,
              q_target: np.ndarray | None, cons: tuple, cfg: CBiRRTConfig, connect: bool, step_m: float = 0.004,
              step_rot_rad: float = 0.04, max_steps: int = 200) -> tuple[int, bool]:
    """Grow ``tree`` from node i toward the object pose ``T_target`` (and, when given, the configuration
    ``q_target`` through the null space). Returns (last node, reached); reached means q_target itself was
    joined (with q_target) or the pose reached within 1e-4 (without)."""
    R = problem.robot
    point = problem.T_tool_object[:3, 3]
    q = tree.Q[i]
    if q_target is not None:
        q_target = q + joint_delta(R, q, q_target)  # the same configuration, the short way round
    lam2 = cfg.projection.damping ** 2
    st = edges.stats
    for _ in range(max_steps):
        T = tree.pose(i)
        e = _pose_error(T, T_target)
        ep, er = np.linalg.norm(e[:3]), np.linalg.norm(e[3:])
        if q_target is not None and ep < 1e-4 and er < 1e-3:
            # same object pose: join the target configuration through the null space (a short joint edge)
            if (np.linalg.norm(q_target - q) < 0.05 and _keeps(problem, q, q_target, cons)
                    and edges.free(q, q_target)):
                return tree.add(np.array(q_target, dtype=float), i), True
        elif q_target is None and ep < 1e-4 and er < 1e-3:
            return i, True
        s = min(1.0, step_m / max(ep, 1e-12), step_rot_rad / max(er, 1e-12))
        with st.timed("ts_step"):
            q_new = _ts_step(R, q, point, e * s, q_target, lam2)
        if cons:
            with st.timed("projection"):
                qp = project(problem, q_new, cons, cfg.projection)
            if qp is None:
                st.counts["ts_stop_projection"] += 1
                return i, False
            q_new = qp
        if not _keeps(problem, q, q_new, cons, n=5):
            st.counts["ts_stop_drift"] += 1
            return i, False
        T_new = R.fk(q_new) @ problem.T_tool_object
        e_new = _pose_error(T_new, T_target)
        progress = (np.linalg.norm(e[:3]) + 0.05 * np.linalg.norm(e[3:])) - (np.linalg.norm(e_new[:3]) + 0.05 * np.linalg.norm(e_new[3:]))
        if progress < 1e-5 and (q_target is None or np.linalg.norm(q_target - q_new) >= np.linalg.norm(q_target - q) - 1e-6):
            st.counts["ts_stop_no_progress"] += 1
            return i, False
        if not edges.free(q, q_new):
            st.counts["ts_stop_collision"] += 1
            return i, False
        i = tree.add(q_new, i, T_new)
        q = q_new
        if not connect:
            return i, False
    return i, False


def joint_join(problem: PlanningProblem, edges: EdgeChecker, tree: PoseTree, i: int, q_target: np.ndarray,
               cons: tuple, cfg: CBiRRTConfig, step_rad: float = 0.02, max_steps: int = 60) -> tuple[int, bool]:
    """Join node i to a nearby configuration by small joint-space steps, each projected onto ``cons`` and
    checked (edge and constraint drift): for two trees that meet in pose but differ by a small rotation
    or by the arm's self-motion, which the task-space step cannot remove."""
    q = tree.Q[i]
    q_target = q + joint_delta(problem.robot, q, q_target)
    for _ in range(max_steps):
        d = q_target - q
        dist = float(np.linalg.norm(d))
        q_new = q_target.copy() if dist <= step_rad else q + d * (step_rad / dist)
        if cons:
            qp = project(problem, q_new, cons, cfg.projection)
            if qp is None:
                return i, False
            q_new = qp
        if float(np.linalg.norm(q_target - q_new)) >= dist - 1e-6:
            return i, False
        if not _keeps(problem, q, q_new, cons, n=5) or not edges.free(q, q_new):
            return i, False
        i = tree.add(q_new, i)
        q = q_new
        if float(np.linalg.norm(q_target - q)) < 1e-9:
            return i, True
    return i, False


def _local_rotation(T_near: np.ndarray, T_rand: np.ndarray, max_rad: float) -> np.ndarray:
    """T_rand with its rotation brought within ``max_rad`` of T_near's along the geodesic: in a passage
    the object must mostly translate, and a far rotation (the spin of a nut, free in the TSR) only blocks
    the extension at its first step."""
    r = matrix_to_rotvec(T_rand[:3, :3] @ T_near[:3, :3].T)
    a = float(np.linalg.norm(r))
    if a <= max_rad:
        return T_rand
    out = T_rand.copy()
    out[:3, :3] = rotvec_to_matrix(r * (max_rad / a)) @ T_near[:3, :3]
    return out


def _closest_approach(S: PoseTree, G: PoseTree) -> tuple[float, float]:
    """How close the trees came (position m, angle rad): tells a blocked passage from a slow search."""
    P, Rg = np.array(G.P).reshape(-1, 3), np.array(G.R).reshape(-1, 3, 3)
    best = (np.inf, np.inf)
    for p_, r_ in zip(S.P, S.R) if len(P) else ():
        dp = np.linalg.norm(P - p_, axis=1)
        k = int(np.argmin(dp))
        ang = float(np.arccos(np.clip((np.trace(Rg[k] @ r_.T) - 1) / 2, -1, 1)))
        if dp[k] < best[0]:
            best = (float(dp[k]), ang)
    return best


def connect_trees_ts(problem: PlanningProblem, edges: EdgeChecker, starts, goals, cons: tuple, region,
                     cfg: CBiRRTConfig, rng: np.random.Generator, deadline: float, goal_sampler=None,
                     demo_poses: np.ndarray | None = None, R_pref: np.ndarray | None = None):
    """The CBiRRT loop with task-space extension: random object poses in ``region`` (a TSR or union) or,
    with probability ``cfg.demo_sample_prob``, near one of the segment's demonstrated poses
    (``demo_poses``, world frame, with noise), extension of one tree toward
    it, then the other tree connects to the new node (pose and configuration). Returns (path from a start
    root to a goal root, info).

    Why the demonstrated poses: a guiding TSR is the box of the segment's feasible samples, centimetres
    wide, while the free part of a 5-stud wheel passage is a millimetre tube in five dimensions; a target
    drawn from the box almost always points the extension into a wall. The demonstrated poses lie along the
    tube (Gaussian noise of 0.3 x the clearance keeps most of them inside), so extending toward them
    advances along it. They are the paper's core TSR, sampled where the
    demonstration actually went. ``R_pref`` (the goal's rotation, on stages that lead to the goal without
    a free segment in between): half of the targets take it, so the trees turn toward it as they grow."""
    st = edges.stats
    S, G = PoseTree(problem, starts), PoseTree(problem, goals)
    A, B, a_is_start = S, G, True
    w = max(problem.object_radius_m, 0.02)
    it = 0
    while it < cfg.max_iters and time.perf_counter() < deadline:
        it += 1
        if not grow_goals(G, S, goal_sampler, cfg, rng, st):
            continue
        if demo_poses is not None and len(demo_poses) and rng.random() < cfg.demo_sample_prob:
            T_rand = demo_poses[int(rng.integers(len(demo_poses)))].copy()
            T_rand[:3, 3] += rng.normal(0.0, 0.3 * problem.clearance_m, 3)
        else:
            T_rand = region.sample(rng)
        if R_pref is not None and rng.random() < 0.5:
            T_rand[:3, :3] = R_pref  # turn toward the goal's rotation (a little per extension, see below)
        with st.timed("tree_nearest"):
            ia = A.nearest_pose(T_rand, w)
        T_rand = _local_rotation(A.pose(ia), T_rand, cfg.ts_max_rot_rad)
        ia, _ = ts_extend(problem, edges, A, ia, T_rand, None, cons, cfg, connect=True)
        with st.timed("tree_nearest"):
            ib = B.nearest_pose(A.pose(ia), w, A.Q[ia], cfg.join_posture_m_per_rad)
        ib, reached = ts_extend(problem, edges, B, ib, A.pose(ia), A.Q[ia], cons, cfg, connect=True)
        if not reached:
            e = _pose_error(B.pose(ib), A.pose(ia))
            if np.linalg.norm(e[:3]) < cfg.join_m and np.linalg.norm(e[3:]) < cfg.join_rad:
                with st.timed("joint_join"):
                    ib, reached = joint_join(problem, edges, B, ib, A.Q[ia], cons, cfg)
        if reached:
            pa, pb = A.path_to(ia), B.path_to(ib)
            path = pa + pb[::-1][1:] if a_is_start else pb + pa[::-1][1:]
            return list(unwrap_path(problem.robot, path)), {"iterations": it, "tree_sizes": [len(S), len(G)],
                                                            "extension": "task space"}
        A, B, a_is_start = B, A, not a_is_start
    best = _closest_approach(S, G)
    return None, {"iterations": it, "tree_sizes": [len(S), len(G)], "extension": "task space",
                  "closest_m_rad": [round(best[0], 5), round(best[1], 4)]}
