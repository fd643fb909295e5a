"""One call for the planners of the paper's Table 1: ``plan(problem, method, cfg, rng) -> PlanResult``.

Methods (:class:`Method`; the paper's planners 1-4, OMPL's RRTConnect and the Section 6 race):

- ``cbirrt``: CBiRRT without learned constraints (planner 1);
- ``cbirrt-bridge``: CBiRRT with bridge-test sampling (planner 2);
- ``cbirrt-guiding``: the guiding constraints only (planner 3);
- ``cbirrt-guiding-pose``: guiding and pose constraints (planner 4, the paper's method, the default);
- ``ompl-rrtconnect``: OMPL's RRTConnect on the same checker, start and goals;
- ``race``: ``cbirrt-guiding-pose``, ``cbirrt-guiding`` and ``cbirrt`` in parallel processes, the first
  valid path wins; the entrants that do not keep the pose constraint run when the start or the goal
  violates it, to their time limit. The
  race starts its entrants on a task, so it runs one level up, in :func:`pipeline.plan_stage.plan_task`;
  :func:`plan` refuses it.

A method that does not plan with the pose constraint is "not applicable" to a task with a hard orientation
requirement (the cup): it may tilt the cup, as in the paper. Every path is validated independently
(:func:`validate_path`); a path that fails validation is a failure.
"""
from __future__ import annotations

import dataclasses
import logging
import time
from enum import StrEnum

import numpy as np

from pipeline.planning.cbirrt import CBiRRTConfig, PlanResult, PlanStatus
from pipeline.planning.guided import guided_cbirrt
from pipeline.planning.ompl_backend import ompl_rrtconnect
from pipeline.planning.problem import PlanningProblem
from pipeline.planning.validation import validate_path

__all__ = ["Method", "METHODS", "DEFAULT_METHOD", "as_method", "plan", "not_applicable", "validated", "uses_pose_constraint",
           "is_applicable"]

log = logging.getLogger(__name__)


class Method(StrEnum):
    """The planners; a ``StrEnum``, so ``Method("cbirrt") is Method.CBIRRT`` and members print as values."""

    CBIRRT = "cbirrt"  # the paper's planner 1: CBiRRT from start to goal, no learned constraint
    CBIRRT_BRIDGE = "cbirrt-bridge"  # planner 2: planner 1 with bridge-test samples, for narrow passages
    CBIRRT_GUIDING = "cbirrt-guiding"  # planner 3: the guiding TSRs only
    CBIRRT_GUIDING_POSE = "cbirrt-guiding-pose"  # planner 4, the paper's method: guiding TSRs and the pose constraint
    OMPL_RRTCONNECT = "ompl-rrtconnect"  # OMPL's RRTConnect on the same checks, unconstrained
    RACE = "race"  # Section 6: planners 4, 3 and 1 in parallel, the first validated path wins


METHODS = tuple(m.value for m in Method)
DEFAULT_METHOD = Method.CBIRRT_GUIDING_POSE

#: the CBiRRT variants: which learned constraints each plans with, and its sampler
_CBIRRT_VARIANTS = {
    Method.CBIRRT: dict(use_pose=False, use_guiding=False),
    Method.CBIRRT_BRIDGE: dict(use_pose=False, use_guiding=False, sampler="bridge"),
    Method.CBIRRT_GUIDING: dict(use_pose=False, use_guiding=True),
    Method.CBIRRT_GUIDING_POSE: dict(use_pose=True, use_guiding=True),
}


def as_method(method: str | Method) -> Method:
    """``method`` as a :class:`Method`; a ValueError naming the known ones otherwise."""
    try:
        return Method(method)
    except ValueError:
        raise ValueError(f"unknown planning method {method!r}; methods: {', '.join(METHODS)}") from None


def uses_pose_constraint(method: str | Method) -> bool:
    return as_method(method) in (Method.CBIRRT_GUIDING_POSE, Method.RACE)


def is_applicable(problem: PlanningProblem, method: str | Method) -> bool:
    """False for methods without the pose constraint on a task with a hard requirement (the cup)."""
    return problem.requirement is None or uses_pose_constraint(method)


def not_applicable(method: Method) -> PlanResult:
    return PlanResult(PlanStatus.NOT_APPLICABLE, None, 0.0, {}, f"{method} does not keep the pose constraint and "
                      f"may violate the task's orientation requirement", method=method)


def plan(problem: PlanningProblem, method: str | Method = DEFAULT_METHOD, cfg: CBiRRTConfig = CBiRRTConfig(),
         rng: np.random.Generator | None = None, validate: bool = True) -> PlanResult:
    """Plan with ``method`` and validate the path (:func:`validated`). ``stats["validation"]`` holds the
    validation report."""
    method = as_method(method)
    if rng is None:
        raise ValueError("plan() needs an explicit numpy.random.Generator (rng)")
    if method is Method.RACE:
        raise ValueError("the race starts its entrants on a task: plan it with pipeline.plan_stage.plan_task")
    if not is_applicable(problem, method):
        return not_applicable(method)
    if problem.requirement is not None and not problem.constraints and uses_pose_constraint(method):
        raise ValueError("the task has an orientation requirement but the problem has no pose constraint")
    if problem.pose_violation and uses_pose_constraint(method):
        return PlanResult(PlanStatus.FAILURE, None, 0.0, {}, problem.pose_violation, method=method)
    if method is Method.OMPL_RRTCONNECT:
        res = ompl_rrtconnect(problem, rng, cfg)
    else:
        res = guided_cbirrt(problem, rng, cfg, **_CBIRRT_VARIANTS[method])
    res = dataclasses.replace(res, method=method)
    return validated(problem, res) if validate else res


def validated(problem: PlanningProblem, res: PlanResult) -> PlanResult:
    """``res`` with its path validated independently under the constraints each edge was planned with: a
    success whose path fails validation becomes a failure with the validator's reason."""
    if res.status is not PlanStatus.SUCCESS:
        return res
    t0 = time.perf_counter()
    rep = validate_path(problem, res.path, edge_constraints=res.edge_constraints)
    stats = dict(res.stats)
    stats["validation"] = {"ok": rep.ok, "reason": rep.reason, "n_checks": rep.n_checks,
                           "worst_constraint": rep.worst_constraint, "time_s": round(time.perf_counter() - t0, 3)}
    if not rep.ok:
        log.warning("%s path failed validation: %s", res.method, rep.reason)
        return dataclasses.replace(res, status=PlanStatus.FAILURE, stats=stats,
                                   reason=f"the path failed validation: {rep.reason}")
    return dataclasses.replace(res, stats=stats, reason="")
