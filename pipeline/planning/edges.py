"""Edge checking that cannot tunnel through a millimetre passage, at the cost of few checks far from it.

Conservative advancement (the idea of Schwarzer, Saha & Latombe 2005, simplified to a motion bound):
along a straight joint-space edge, a step that moves no point of the arm or of the held object by more than
its current distance to the environment cannot reach the environment. Steps are that distance, at most
``coarse_m`` (which also bounds the resolution of the self-collision checks: the clearance query covers the
environment only) and at least a quarter of the resolution (half the tightest clearance, the issue's
requirement), so no point moves more than the resolution between two checks, and far less in contact.
Every step ends with the full collision check (self, arm-environment, object-environment, object-robot).
"""
from __future__ import annotations

import time
from collections import defaultdict

import numpy as np

from .problem import PlanningProblem
from .validation import LINK_REACH_M, lever_arms

__all__ = ["PlanStats", "EdgeChecker"]


class PlanStats:
    """Counters and per-part timers of one planning run (collision checks, clearance queries,
    projections, IK calls, tree operations)."""

    def __init__(self):
        self.counts: dict = defaultdict(int)
        self.times_s: dict = defaultdict(float)

    def timed(self, part: str):
        stats = self

        class _T:
            def __enter__(self):
                self.t0 = time.perf_counter()

            def __exit__(self, *exc):
                stats.times_s[part] += time.perf_counter() - self.t0
                stats.counts[part] += 1

        return _T()

    def to_dict(self) -> dict:
        return {"counts": dict(self.counts), "times_s": {k: round(v, 4) for k, v in self.times_s.items()}}


class EdgeChecker:
    """Straight-line edge checks in joint space for one problem. ``resolution_m`` defaults to half the
    problem's tightest clearance (as the validator); ``coarse_m`` caps a step's motion of any point (m)."""

    def __init__(self, problem: PlanningProblem, resolution_m: float | None = None, coarse_m: float = 0.02,
                 stats: PlanStats | None = None, strict_tol_m: float = 0.0):
        self.problem = problem
        # near obstacles the planner checks at the validator's resolution (half the clearance) with a stricter
        # penetration tolerance when the checker takes one: its paths then pass the validation
        self.res = float(resolution_m if resolution_m is not None else problem.clearance_m / 2)
        self.strict_tol = strict_tol_m
        try:
            problem.checker.in_collision(problem.q_start, tol_m=strict_tol_m)
            self._tol_kw = {"tol_m": strict_tol_m}
        except TypeError:
            self._tol_kw = {}
        self.coarse = max(float(coarse_m), self.res)
        self.stats = stats if stats is not None else PlanStats()
        self._clearance = getattr(problem.checker, "clearance", None)

    def in_collision(self, q: np.ndarray) -> bool:
        with self.stats.timed("collision_check"):
            return bool(self.problem.checker.in_collision(q, **self._tol_kw))

    def motion_rate(self, q0: np.ndarray, q1: np.ndarray) -> float:
        """Bound (m per unit of the edge parameter) on the speed of the object's and the gripper's points
        along the edge q0 -> q1: the smaller of the per-joint lever-arm bound and the first-order Jacobian
        speed plus a second-order term, (sum |dq|)^2 * r_max, that covers the Jacobian's change along the
        edge. The Jacobian bound is much tighter on the short task-space steps inside a passage."""
        d = np.asarray(q1) - np.asarray(q0)
        dq = np.abs(d)
        r = np.maximum(lever_arms(self.problem, q0), lever_arms(self.problem, q1))
        r = r + np.sum(dq * r)
        m_lever = float(np.sum(dq * r))
        if m_lever <= 4 * self.res:
            return m_lever
        P = self.problem
        rho = max(P.object_radius_m, float(np.linalg.norm(P.T_tool_object[:3, 3])) + LINK_REACH_M)
        speeds = []
        for qe in (q0, q1):
            J, _ = P.robot.jacobian(qe, P.T_tool_object[:3, 3])
            speeds.append(float(np.linalg.norm(J[:3] @ d) + np.linalg.norm(J[3:] @ d) * rho))
        # speed(s) <= speed(0) + s K and <= speed(1) + (1 - s) K, so max speed <= (speed(0) + speed(1) + K) / 2,
        # K bounding the change of the speed along the edge: sum_i sum_j |dq_i| |dq_j| r_max(i, j)
        cum = np.cumsum(dq[::-1])[::-1]  # sum over j >= i of |dq_j|
        K = float(np.sum(dq * cum * r) * 2.0)
        return min(m_lever, 0.5 * (speeds[0] + speeds[1] + K))

    def free(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """True when the edge q0 -> q1 is collision-free (q0 is assumed checked; q1 is checked)."""
        q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
        M = self.motion_rate(q0, q1)
        if M <= self.res or self._clearance is None:
            n = max(1, int(np.ceil(M / self.res)))
            return not any(self.in_collision(q0 + (q1 - q0) * (k / n)) for k in range(1, n + 1))
        s = 0.0
        d = self._query(q0)
        while True:
            # conservative advancement: a motion shorter than the clearance cannot reach the environment; in
            # contact (clearance below the resolution) the step is floored at a quarter of the resolution,
            # so that a grazing contact the planner steps over stays shallower than the validator's tolerance
            step = min(self.coarse, max(d, self.res / 4))
            s = min(1.0, s + step / M)
            q = q0 + (q1 - q0) * s
            if self.in_collision(q):
                return False
            if s >= 1.0:
                return True
            d = self._query(q)

    def clearance(self, q: np.ndarray, max_m: float) -> float:
        """Distance (m) of the arm and object from the environment, capped at ``max_m``; ``max_m`` when the
        checker cannot tell."""
        if self._clearance is None:
            return max_m
        with self.stats.timed("clearance_query"):
            return float(self._clearance(q, max_m))

    def _query(self, q: np.ndarray) -> float:
        with self.stats.timed("clearance_query"):
            return float(self._clearance(q, self.coarse))
