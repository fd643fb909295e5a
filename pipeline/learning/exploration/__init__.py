"""Task-space exploration around every demonstrated pose (paper Section 4.2).

Around demonstrated pose i: random rotations (uniform random axis, uniform random spin up to
``rotation_max_rad``) and translations (uniform in a cube sized by the moving object, in the reference
frame); samples outside the pose constraint are drawn again; each is checked against the environment with
PyBullet (object only). Sampling stops at ``n_feasible_max`` feasible or ``n_total_max`` samples. Straight
SE(3) lines, checked so that no point of the object moves more than half the tightest clearance between
checks, join feasible samples into the class reachable from the demonstrated pose (or from the feasible
sample nearest to it when the demonstrated pose itself collides). The feasible-sample ratio of pose i is
|that class| / |all samples of pose i|. Each pose has its own generator seeded by (seed, i), so results do
not depend on the number of worker processes.
"""
from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from pipeline.core.tsr import TSR
from pipeline.learning.exploration.connectivity import PoseExploration, explore_pose
from pipeline.learning.exploration.sampling import (ExplorationConfig, ExplorationScales, QueryChecker,
                                                    exploration_scales)
from pipeline.learning.exploration.workers import ExplorationWorkers, run_jobs

__all__ = ["ExplorationConfig", "PoseExploration", "ExplorationResult", "ExplorationScales", "QueryChecker",
           "ExplorationWorkers", "explore", "explore_pose", "exploration_scales"]


@dataclass(frozen=True)
class ExplorationResult:
    poses: list = field(default_factory=list)
    ratios: np.ndarray = field(default_factory=lambda: np.zeros(0))
    n_checks: int = 0
    wall_time_s: float = 0.0
    n_processes: int = 1  # processes that explored (this one and the helpers started)


def explore(task, T_ref_demo: np.ndarray, pose_tsr: TSR, clearance_m: float,
            cfg: ExplorationConfig = ExplorationConfig(), seed: int = 0, progress=None,
            workers: ExplorationWorkers | None = None) -> ExplorationResult:
    """Explore around each demonstrated pose (N, 4, 4) in the reference frame, checking lines at half the
    tightest clearance ``clearance_m``; ``progress(done, total)``. On ``workers`` (opened for ``task`` with
    ``cfg``) when given, else on workers of its own, closed at the end."""
    t0 = time.perf_counter()
    sc = exploration_scales(task, cfg, clearance_m)
    n = len(T_ref_demo)
    chunks = [list(range(k, min(n, k + 5))) for k in range(0, n, 5)]
    jobs = [(c, [T_ref_demo[i] for i in c], pose_tsr.to_dict(), cfg, sc, seed) for c in chunks]
    results: dict[int, PoseExploration] = {}

    def on_batch(batch):
        for i, r in batch:
            results[i] = r
        if progress:
            progress(len(results), n)

    with ExplorationWorkers(task, cfg) if workers is None else nullcontext(workers) as w:
        run_jobs(w, jobs, on_batch)
        n_proc = w.n_processes
    poses = [results[i] for i in range(n)]
    return ExplorationResult(poses=poses, ratios=np.array([p.ratio for p in poses]),
                             n_checks=sum(p.n_checks for p in poses), wall_time_s=time.perf_counter() - t0,
                             n_processes=n_proc)
