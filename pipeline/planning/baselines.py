"""The samplers of the paper's baseline planners that are not uniform: planner 2's bridge test."""
from __future__ import annotations

import numpy as np

from pipeline.planning.cbirrt import CBiRRTConfig
from pipeline.planning.edges import EdgeChecker
from pipeline.planning.problem import PlanningProblem

__all__ = ["bridge_sampler"]


def bridge_sampler(problem: PlanningProblem, edges: EdgeChecker, cfg: CBiRRTConfig, uniform_share: float = 0.5,
                   tries: int = 10):
    """Hsu et al. 2003's bridge test mixed with uniform samples: q1 in collision, q2 ~ N(q1, sigma) in
    collision, their midpoint free -> a sample in a narrow passage."""
    lo, hi = problem.robot.lower, problem.robot.upper

    def sample(rng, tree):
        if rng.random() < uniform_share:
            return rng.uniform(lo, hi)
        for _ in range(tries):
            q1 = rng.uniform(lo, hi)
            if not edges.in_collision(q1):
                continue
            q2 = np.clip(q1 + rng.normal(0.0, cfg.bridge_sigma_rad, len(q1)), lo, hi)
            if not edges.in_collision(q2):
                continue
            qm = (q1 + q2) / 2
            if not edges.in_collision(qm):
                edges.stats.counts["bridge_samples"] += 1
                return qm
        return None

    return sample
