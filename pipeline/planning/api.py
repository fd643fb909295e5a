"""One call for every planner of the planning issue: ``plan(problem, method, cfg, rng) -> PlanResult``.

Methods (the paper's Table 1 planners 1-4, OMPL's RRTConnect and the Section 6 race):

- ``cbirrt``: CBiRRT without learned constraints (planner 1);
- ``cbirrt-bridge``: CBiRRT with bridge-test sampling (planner 2);
- ``cbirrt-guiding``: the guiding constraints only (planner 3);
- ``cbirrt-guiding-pose``: guiding and pose constraints (planner 4, the paper's method, the default);
- ``ompl-rrtconnect``: OMPL's RRTConnect on the same checker, start and goals;
- ``race``: ``cbirrt-guiding-pose`` and ``cbirrt`` in parallel processes, the first valid path wins.

A method that does not plan with the pose constraint is "not applicable" to a task with a hard orientation
requirement (the cup): it may tilt the cup, as in the paper. Every path is validated independently
(:func:`validate_path`); a path that fails validation is a failure.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from .cbirrt import CBiRRTConfig, PlanResult
from .guided import guided_cbirrt
from .problem import PlanningProblem
from .validation import validate_path

__all__ = ["METHODS", "DEFAULT_METHOD", "plan", "uses_pose_constraint", "is_applicable"]

log = logging.getLogger(__name__)

METHODS = ("cbirrt", "cbirrt-bridge", "cbirrt-guiding", "cbirrt-guiding-pose", "ompl-rrtconnect", "race")
DEFAULT_METHOD = "cbirrt-guiding-pose"
_POSE = {"cbirrt-guiding-pose", "race"}


def uses_pose_constraint(method: str) -> bool:
    return method in _POSE


def is_applicable(problem: PlanningProblem, method: str) -> bool:
    """False for methods without the pose constraint on a task with a hard requirement (the cup)."""
    return problem.requirement is None or uses_pose_constraint(method)


def plan(problem: PlanningProblem, method: str = DEFAULT_METHOD, cfg: CBiRRTConfig = CBiRRTConfig(),
         rng: np.random.Generator | None = None, validate: bool = True) -> PlanResult:
    """Plan with ``method`` and validate the path. Status "success", "failure" (with a reason) or
    "not_applicable". ``stats["validation"]`` holds the validation report."""
    if method not in METHODS:
        raise ValueError(f"unknown planning method {method!r}; methods: {', '.join(METHODS)}")
    if rng is None:
        raise ValueError("plan() needs an explicit numpy.random.Generator (rng)")
    if not is_applicable(problem, method):
        return PlanResult("not_applicable", None, 0.0, {}, f"{method} does not keep the pose constraint and may "
                                                           f"violate the task's orientation requirement", method=method)
    if problem.requirement is not None and not problem.constraints and uses_pose_constraint(method):
        raise ValueError("the task has an orientation requirement but the problem has no pose constraint")
    if method == "cbirrt":
        res = guided_cbirrt(problem, rng, cfg, use_pose=False, use_guiding=False)
    elif method == "cbirrt-bridge":
        res = guided_cbirrt(problem, rng, cfg, use_pose=False, use_guiding=False, sampler="bridge")
    elif method == "cbirrt-guiding":
        res = guided_cbirrt(problem, rng, cfg, use_pose=False, use_guiding=True)
    elif method == "cbirrt-guiding-pose":
        res = guided_cbirrt(problem, rng, cfg, use_pose=True, use_guiding=True)
    elif method == "ompl-rrtconnect":
        from .ompl_backend import ompl_rrtconnect

        res = ompl_rrtconnect(problem, rng, cfg)
    else:
        from .race import race

        res = race(problem, rng, cfg)
    res = PlanResult(res.status, res.path, res.time_s, res.stats, res.reason, res.edge_constraints, method)
    if res.status != "success" or not validate:
        return res
    t0 = time.perf_counter()
    rep = validate_path(problem, res.path, edge_constraints=res.edge_constraints)
    stats = dict(res.stats)
    stats["validation"] = {"ok": rep.ok, "reason": rep.reason, "n_checks": rep.n_checks,
                           "worst_constraint": rep.worst_constraint, "time_s": round(time.perf_counter() - t0, 3)}
    if not rep.ok:
        log.warning("%s path failed validation: %s", method, rep.reason)
        return PlanResult("failure", res.path, res.time_s, stats, f"the path failed validation: {rep.reason}",
                          res.edge_constraints, method)
    return PlanResult("success", res.path, res.time_s, stats, "", res.edge_constraints, method)
