"""Learning benchmark: per task, segments vs the true passage time,
learning time, exploration throughput against the raw cost of its object checks measured in the same run;
and the segmentation algorithms against baselines measured side by side.

Throughput has two baselines: ``raw_check_us``, one contact check at (perturbed) demonstrated poses, and a
bare replay of exactly the queries that the exploration of every 4th pose made (contact checks and
capped distance queries). ``loop_ratio_vs_replay`` is that exploration loop's time over its replay (the
cost of everything around the PyBullet calls); ``wall_ratio_vs_replay`` is the whole learning run's
exploration CPU time (wall x the processes that explored, worker start-up and load imbalance included) per
query over the replay's time per query."""
from __future__ import annotations

import itertools
import json
import time
from dataclasses import replace
from math import comb

import numpy as np
from scipy.optimize import minimize

from pipeline.core.bullet import pb
from mocap_io.transforms import matrix_to_quat
from tasks import build_scene, demo_truth_path, get_task
from pipeline.learning.demonstration import load_demonstration
from pipeline.learning.exploration import ExplorationConfig, QueryChecker, exploration_scales, explore_pose
from pipeline.learning.learn import LearnConfig, learn
from pipeline.learning.segmentation import fit_staircase, tv_denoise
from pipeline.core.tsr import TSR

try:  # optional: the segmentation benchmark's third baseline (pip install cvxpy)
    import cvxpy as cp
except ImportError:
    cp = None

__all__ = ["bench_task", "bench_segmentation", "LoggingChecker", "replay_queries", "explore_logged"]


class LoggingChecker(QueryChecker):
    """A :class:`QueryChecker` that records every query as (p, q, cap), cap None for a contact check, so
    that the queries can be replayed bare (their time is measured there, not here: timing each ~20 us
    query would itself cost a few percent)."""

    def __init__(self, scene, log: list):
        super().__init__(scene)
        self.log = log

    def __call__(self, p, q) -> bool:
        self.log.append((p, q, None))
        return super().__call__(p, q)

    def clearance_pq(self, p, q, cap: float) -> float:
        self.log.append((p, q, cap))
        return super().clearance_pq(p, q, cap)


def replay_queries(scene, log: list) -> float:
    """Seconds to run the logged queries again with nothing else in the loop (the raw PyBullet cost of an
    exploration's checks)."""
    coll, clear = scene.object_in_collision_pq, scene.object_clearance_pq
    t0 = time.perf_counter()
    for p, q, cap in log:
        if cap is None:
            coll(p, q)
        else:
            clear(p, q, cap)
    return time.perf_counter() - t0


def explore_logged(task, T_ref_demo: np.ndarray, indices, pose_tsr: TSR, clearance_m: float,
                   cfg: ExplorationConfig = ExplorationConfig(), seed: int = 0, repeats: int = 3) -> dict:
    """Explore the demonstrated poses ``indices`` in this process (as :func:`~pipeline.learning.exploration.explore`
    does, same seeds), logging every PyBullet query, then replay the log bare on the same scene; both
    ``repeats`` times, alternating, keeping the fastest of each (the same seeds give the same queries).

    Returns ``{"explore_s", "replay_s", "n_queries", "overhead_ratio"}``: the exploration's own time
    (scene building excluded) against the raw cost of exactly its checks, measured side by side."""
    sc = exploration_scales(task, cfg, clearance_m)
    client = pb.connect(pb.DIRECT)
    t_explore, t_replay = [], []
    try:
        scene = build_scene(task, client, split_object_checks=True)  # as the exploration's workers
        log: list = []
        for r in range(max(1, repeats)):
            t0 = time.perf_counter()
            for i in indices:  # the first pass records the queries; the others run as explore() does
                explore_pose(scene, task.T_world_ref, T_ref_demo[i], pose_tsr, cfg, sc,
                             np.random.default_rng([seed, int(i)]),
                             checker=LoggingChecker(scene, log) if r == 0 else None)
            t_explore.append(time.perf_counter() - t0)
            t_replay.append(replay_queries(scene, log))
    finally:
        pb.disconnect(client)
    return {"explore_s": min(t_explore), "replay_s": min(t_replay), "n_queries": len(log),
            "overhead_ratio": min(t_explore) / min(t_replay)}


def _raw_check_cost(task, poses: np.ndarray, n: int = 2000) -> float:
    """Seconds per object-only check at (perturbed) demonstrated poses, nothing else in the loop."""
    c = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, c, split_object_checks=True)  # as the exploration's workers
        rng = np.random.default_rng(0)
        idx = rng.integers(0, len(poses), n)
        T = task.T_world_ref @ poses[idx]
        T[:, :3, 3] += rng.uniform(-0.003, 0.003, (n, 3))
        P, Q = T[:, :3, 3].tolist(), matrix_to_quat(T[:, :3, :3]).tolist()
        t0 = time.perf_counter()
        for p, q in zip(P, Q):
            scene.object_in_collision_pq(p, q)
        return (time.perf_counter() - t0) / n
    finally:
        pb.disconnect(c)


def bench_task(name: str, seed: int = 0, workers: int = 2, repeats: int = 3) -> dict:
    """One paper task learned ``repeats`` times with the same seed (the same constraints each time): the
    run of median total time is reported, with every run's total beside it (the VM's timing noise)."""
    task = get_task(name)
    demo = load_demonstration(task)
    cfg = LearnConfig()
    cfg = replace(cfg, exploration=replace(cfg.exploration, n_workers=workers))
    runs = sorted((learn(task, demo, cfg, np.random.default_rng(seed)) for _ in range(max(1, repeats))),
                  key=lambda r: r.timings_s["total"])
    L = runs[len(runs) // 2]
    raw = _raw_check_cost(task, demo.T_ref_obj)
    # the exploration loop against a bare replay of exactly its PyBullet queries, side by side
    every4 = range(0, len(demo.T_ref_obj), 4)
    rep = explore_logged(task, demo.T_ref_obj, every4, L.pose_constraint_world, L.clearance_m, cfg.exploration,
                         seed=L.meta["seed_exploration"])
    replay_per_query = rep["replay_s"] / rep["n_queries"]
    passage = json.loads(demo_truth_path(name).read_text())["passage_time_s"]
    dur = float(demo.times_s[-1] - demo.times_s[0])
    bounds = [float(L.times_s[s]) for s, _ in L.segments[1:]]
    err = min(abs(b - passage) for b in bounds) if bounds else float("inf")
    wall = L.meta["exploration_wall_s"]
    procs = L.meta["exploration_processes"]  # helpers start only for long explorations
    return {"task": name, "segments": [list(s) for s in L.segments], "boundary_times_s": bounds,
            "passage_time_s": passage, "boundary_error_s": err, "boundary_error_fraction": err / dur,
            "demo_duration_s": dur, "learning_time_s": L.timings_s["total"], "timings_s": L.timings_s,
            "learning_times_s": [r.timings_s["total"] for r in runs],
            "n_checks": L.meta["n_checks"], "raw_check_us": raw * 1e6,
            "exploration_processes": procs,
            "exploration_cpu_per_check_us": wall * procs / L.meta["n_checks"] * 1e6,
            "throughput_ratio_vs_raw": wall * procs / L.meta["n_checks"] / raw,
            "replay": {"poses": len(every4), "queries": rep["n_queries"],
                       "explore_s": rep["explore_s"], "replay_s": rep["replay_s"],
                       "replay_us_per_query": replay_per_query * 1e6},
            "loop_ratio_vs_replay": rep["overhead_ratio"],
            "wall_ratio_vs_replay": wall * procs / L.meta["n_checks"] / replay_per_query,
            "pose_constraint_rpy_bounds": [[None if not np.isfinite(v) else float(v) for v in r]
                                           for r in L.pose_constraint_world.Bw[3:]],
            "guiding": ["free" if t is None else "TSR" for _, t in L.guiding_ref]}


def bench_segmentation(seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    n = 200
    y = np.r_[0.03 * np.ones(70), 0.5 * np.ones(40), 0.95 * np.ones(90)] + 0.05 * rng.normal(size=n)
    lam = 0.5
    t0 = time.perf_counter()
    for _ in range(20):
        x = tv_denoise(y, lam)
    t_tv = (time.perf_counter() - t0) / 20
    D = np.diff(np.eye(n), axis=0)
    g = lambda z: (0.5 * np.sum((y - D.T @ z) ** 2), -D @ (y - D.T @ z))  # noqa: E731
    t0 = time.perf_counter()
    res = minimize(g, np.zeros(n - 1), jac=True, method="L-BFGS-B", bounds=[(-lam, lam)] * (n - 1),
                   options={"maxiter": 50000, "ftol": 1e-15, "gtol": 1e-12})
    t_qp = time.perf_counter() - t0
    qp_err = float(np.max(np.abs((y - D.T @ res.x) - x)))
    if cp is not None:
        xv = cp.Variable(n)
        prob = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(xv - y) + lam * cp.norm1(cp.diff(xv))))
        t0 = time.perf_counter()
        prob.solve()
        t_cvx = time.perf_counter() - t0
        cvx = {"cvxpy_s": t_cvx, "tv_speedup_vs_cvxpy": t_cvx / t_tv, "cvxpy_solver": prob.solver_stats.solver_name,
               "cvxpy_max_abs_difference": float(np.max(np.abs(xv.value - x)))}
    else:
        cvx = {"cvxpy_s": None, "note_cvxpy": "cvxpy not installed (pip install cvxpy, or the 'bench' extra)"}
    t0 = time.perf_counter()
    _, _, sse5 = fit_staircase(y, 5)
    t_dp = time.perf_counter() - t0
    # exhaustive search: measured per placement on k = 3 (all C(199, 2) placements), extrapolated to k = 5
    c1, c2 = np.r_[0, np.cumsum(y)], np.r_[0, np.cumsum(y * y)]
    t0 = time.perf_counter()
    best = np.inf
    count = 0
    for cuts in itertools.combinations(range(1, n), 2):
        b = (0,) + cuts + (n,)
        e = 0.0
        for i in range(3):
            s, t = b[i], b[i + 1]
            m = c1[t] - c1[s]
            e += c2[t] - c2[s] - m * m / (t - s)
        best = min(best, e)
        count += 1
    per = (time.perf_counter() - t0) / count
    t_ex5 = per * comb(n - 1, 4) * 5 / 3
    return {"n": n, "tv_denoise_s": t_tv, "baseline_dual_qp_lbfgsb_s": t_qp, "tv_speedup_vs_qp": t_qp / t_tv,
            "qp_max_abs_difference": qp_err, "fit_staircase_k5_s": t_dp,
            "exhaustive_per_placement_s (measured on k=3)": per, "exhaustive_k5_s (extrapolated)": t_ex5,
            "staircase_speedup_vs_exhaustive": t_ex5 / t_dp, **cvx}
