"""OMPL's RRTConnect (the ``ompl`` package from PyPI) on the same problem: the same collision checker,
the same edge checking (:class:`EdgeChecker` as OMPL's motion validator, so it cannot tunnel either), the
same start and goal configurations. What a robotics user would try first; it knows no constraints.

OMPL seeds its random generator once per process (``ompl.util.RNG.setSeed`` before the first planner):
runs in one process after the first are reproducible only as a sequence; the benchmark runs each trial in
its own worker, seeded from the trial's seed.
"""
from __future__ import annotations

import importlib.util
import logging
import time

import numpy as np

from pipeline.planning.cbirrt import CBiRRTConfig, PlanResult, PlanStatus
from pipeline.planning.edges import EdgeChecker, PlanStats
from pipeline.planning.problem import PlanningProblem

__all__ = ["ompl_available", "ompl_rrtconnect"]

log = logging.getLogger(__name__)
_seeded = False


def ompl_available() -> bool:
    return importlib.util.find_spec("ompl") is not None


def _seed_once(ou, rng: np.random.Generator) -> None:
    """Seed OMPL's generator from ``rng`` once per process (OMPL refuses a second seed), and quiet its log."""
    global _seeded
    if not _seeded:
        try:
            ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))
        except Exception as e:  # noqa: BLE001 - OMPL refuses a second seed; log and go on
            log.debug("OMPL seed not set: %s", e)
        _seeded = True
    try:
        ou.setLogLevel(ou.LogLevel.LOG_WARN)
    except Exception:  # noqa: BLE001
        pass


def ompl_rrtconnect(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig = CBiRRTConfig()) -> PlanResult:
    if not ompl_available():
        return PlanResult(PlanStatus.FAILURE, None, 0.0, {}, "the ompl package is not installed (pip install ompl)")
    # OMPL is imported here, on first use: it is optional and takes ~0.5 s to import
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    _seed_once(ou, rng)
    t0 = time.perf_counter()
    stats = PlanStats()
    edges = EdgeChecker(problem, coarse_m=cfg.coarse_m, stats=stats)
    dof = len(problem.q_start)
    space = ob.RealVectorStateSpace(dof)
    b = ob.RealVectorBounds(dof)
    for i in range(dof):
        b.setLow(i, float(problem.robot.lower[i]))
        b.setHigh(i, float(problem.robot.upper[i]))
    space.setBounds(b)
    ss = og.SimpleSetup(space)

    def to_q(s):
        return np.array([s[i] for i in range(dof)])

    ss.setStateValidityChecker(lambda s: not edges.in_collision(to_q(s)))
    si = ss.getSpaceInformation()

    class _Motion(ob.MotionValidator):
        def checkMotion(self, s1, s2, *rest):
            return edges.free(to_q(s1), to_q(s2))

    mv = _Motion(si)
    si.setMotionValidator(mv)

    def state(q):
        s = space.allocState()
        for i in range(dof):
            s[i] = float(q[i])
        return s

    start, goal = state(problem.q_start), state(problem.q_goals[0])
    ss.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    planner.setRange(float(cfg.step_rad) * 3)
    ss.setPlanner(planner)
    solved = ss.solve(float(cfg.timeout_s))
    dt = time.perf_counter() - t0
    st = {"planner": "ompl.geometric.RRTConnect", "range_rad": float(cfg.step_rad) * 3, **stats.to_dict()}
    if not ss.haveExactSolutionPath():
        return PlanResult(PlanStatus.FAILURE, None, dt, st, f"OMPL RRTConnect found no exact solution within {cfg.timeout_s:.0f} s ({solved})")
    p = ss.getSolutionPath()
    path = np.array([to_q(p.getState(i)) for i in range(p.getStateCount())])
    return PlanResult(PlanStatus.SUCCESS, path, dt, st, edge_constraints=tuple([()] * (len(path) - 1)))
