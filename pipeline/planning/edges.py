"""Edge checking that cannot tunnel through a millimetre passage, at the cost of few checks far from it.

Conservative advancement (the idea of Schwarzer, Saha & Latombe 2005, simplified to a motion bound):
along a straight joint-space edge, a step that moves no point of the arm or of the held object by more than
its current distance to the environment cannot reach the environment. Steps are that distance, at most
``coarse_m`` (which also bounds the resolution of the self-collision checks: the clearance query covers the
environment only) and at least a quarter of the resolution (half the tightest clearance, the
requirement), so no point moves more than the resolution between two checks, and far less in contact.
Every step ends with the full collision check (self, arm-environment, object-environment, object-robot).
"""
from __future__ import annotations

import time
from collections import defaultdict

import numpy as np

from pipeline.planning.problem import PlanningProblem
from pipeline.planning.validation import EdgeEnds, motion_bounds

__all__ = ["PlanStats", "EdgeChecker"]


class PlanStats:
    """Counters and per-part timers of one planning run (collision checks, clearance queries,
    projections, IK calls, tree operations)."""

    def __init__(self):
        self.counts: dict = defaultdict(int)
        self.times_s: dict = defaultdict(float)

    def timed(self, part: str) -> "_Timed":
        return _Timed(self, part)

    def to_dict(self) -> dict:
        return {"counts": dict(self.counts), "times_s": {k: round(v, 4) for k, v in self.times_s.items()}}


class _Timed:
    """``with stats.timed(part):`` adds the block's time and one count to ``part``."""

    __slots__ = ("stats", "part", "t0")

    def __init__(self, stats: PlanStats, part: str):
        self.stats, self.part = stats, part

    def __enter__(self):
        self.t0 = time.perf_counter()

    def __exit__(self, *exc):
        self.stats.times_s[self.part] += time.perf_counter() - self.t0
        self.stats.counts[self.part] += 1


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
        self._clearances = getattr(problem.checker, "clearances", None)
        self._object_clearance = getattr(problem.checker, "object_clearance", None)
        self._ends = EdgeEnds()  # consecutive edges share an end: its lever arms and Jacobian once

    def in_collision(self, q: np.ndarray) -> bool:
        with self.stats.timed("collision_check"):
            return bool(self.problem.checker.in_collision(q, **self._tol_kw))

    def motion_rates(self, q0: np.ndarray, q1: np.ndarray) -> tuple[float, float]:
        """(object, all) bounds (m per unit of the edge parameter) on the speed along the edge q0 -> q1 of
        the held object's points and of every moving point (:func:`validation.motion_bounds`)."""
        return motion_bounds(self.problem, q0, q1, self._ends)

    def free(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """True when the edge q0 -> q1 is collision-free (q0 is assumed checked; q1 is checked)."""
        q0, q1 = np.asarray(q0, dtype=float), np.asarray(q1, dtype=float)
        M_obj, M = self.motion_rates(q0, q1)
        if M <= self.res or self._clearance is None:
            n = max(1, int(np.ceil(M / self.res)))
            return not any(self.in_collision(q0 + (q1 - q0) * (k / n)) for k in range(1, n + 1))
        if self._clearances is None:
            return self._advance_combined(q0, q1, M)
        # split queries: the object's distance is queried at every step with a cap of twice its last value
        # (a query's cost grows with its cap) and spent at the object's speed bound; the arm's only when the
        # motion since its last query (at the bound of every point) has used it up: far from the passage,
        # mostly once per edge. A negative distance is a penetration (the planner's tolerance is 0). The
        # full check (self-collision, object-robot) runs every ``coarse`` of motion and at q1. In contact a
        # step is floored at a quarter of the resolution, so that a grazing contact the planner steps over
        # stays shallower than the validator's tolerance.
        M_obj = max(M_obj, 1e-12)
        floor = self.res / 4
        s, acc = 0.0, 0.0  # acc: motion bound since the last full check
        d_obj, d_arm = self._query2(q0, self.coarse / 4, self.coarse, set_q=True)
        while True:
            ds = min((self.coarse - acc) / M, max(d_obj, floor) / M_obj, max(d_arm, floor) / M)
            s_new = min(1.0, s + ds)
            step = (s_new - s) * M
            s, acc, d_arm = s_new, acc + step, d_arm - step
            q = q0 + (q1 - q0) * s
            full = s >= 1.0 or acc >= self.coarse * (1 - 1e-9)
            if full:
                if self.in_collision(q):
                    return False
                if s >= 1.0:
                    return True
                acc = 0.0
            cap = min(self.coarse, max(self.res, 2.0 * d_obj))
            if full or self._object_clearance is None:
                d_obj, _ = self._query2(q, cap, None, set_q=not full)  # a full check has just set q
                arm_at_q = True
            else:  # the object alone, placed by the arm model: the robot's joints are not set
                d_obj, arm_at_q = self._query_object(q, cap), False
            if d_obj < -self.strict_tol:
                return False
            if d_arm < min(self.coarse, max(d_obj, floor) * M / M_obj):
                _, d_arm = self._query2(q, None, self.coarse, set_q=not arm_at_q)
                if d_arm < -self.strict_tol:
                    return False

    def _advance_combined(self, q0: np.ndarray, q1: np.ndarray, M: float) -> bool:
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

    def _query2(self, q, object_max_m, arm_max_m, set_q: bool) -> tuple[float, float]:
        with self.stats.timed("clearance_query"):
            return self._clearances(q, object_max_m, arm_max_m, set_q=set_q)

    def _query_object(self, q: np.ndarray, max_m: float) -> float:
        with self.stats.timed("clearance_query"):
            return float(self._object_clearance(q, max_m))

    def _query(self, q: np.ndarray) -> float:
        with self.stats.timed("clearance_query"):
            return float(self._clearance(q, self.coarse))
