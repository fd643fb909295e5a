"""One planning trial of the benchmark as a result row (:func:`trial_row`), and the breakdown of planning
time over the rows (:func:`breakdown`): where the time goes, against the raw cost of a collision check
measured in the same trials."""
from __future__ import annotations

import hashlib
import multiprocessing as mp
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.core.bullet import pb
from tasks import build_scene, resolve_task, with_demo_endpoints
from pipeline.learning.cache import learned_for_task
from pipeline.learning.learn import LearnedConstraints
from pipeline.plan_stage import plan_task
from pipeline.planning import CBiRRTConfig, PlanStatus
from pipeline.execution.retiming import RetimeConfig, Trajectory, retime

__all__ = ["trial_row", "check_cost_us", "breakdown", "breakdown_markdown", "machine_label", "learned_in",
           "planned_trajectory"]

_CACHE: dict = {}  # per worker process: task name -> (client, scene), kept between trials


def trial_row(task_spec: str, method: str, seed: int, timeout_s: float, learned, robot: str | None = None,
              pose_scope: str | None = None) -> dict:
    """One planning trial (:func:`plan_task` on this process's cached scene of the task: a built-in name or
    a task file, done by ``robot``, the task's default when None) as a result row, with the raw cost of one
    collision check measured on the same problem."""
    task = resolve_task(task_spec).for_robot(robot)
    if learned is not None:
        task = with_demo_endpoints(task, learned.T_ref_obj)
    key = (task_spec, task.robot.name)
    if key not in _CACHE:
        c = pb.connect(pb.DIRECT)
        _CACHE[key] = (c, build_scene(task, c, with_robot=True))
    _, scene = _CACHE[key]
    tp = plan_task(task, learned, method, replace(CBiRRTConfig(), timeout_s=timeout_s), seed=seed, scene=scene,
                   pose_scope=pose_scope)
    res = tp.result
    c, t = res.stats.get("counts", {}), res.stats.get("times_s", {})
    return {"task": task.name, "method": method, "seed": seed, "robot": task.robot.name, "status": res.status, "reason": res.reason,
            "time_s": round(res.time_s, 3), "n_waypoints": 0 if res.path is None else len(res.path),
            "validation_checks": res.stats.get("validation", {}).get("n_checks", 0),
            "collision_checks": c.get("collision_check", 0), "check_time_s": t.get("collision_check", 0.0),
            "clearance_time_s": t.get("clearance_query", 0.0), "projection_time_s": t.get("projection", 0.0),
            "ik_time_s": t.get("ik", 0.0), "check_cost_us": check_cost_us(tp.problem),
            "path_sha": _path_sha(res.path), "machine": machine_label(),
            "pose_scope": task.pose_scope if pose_scope is None else str(pose_scope)}


def _path_sha(path) -> str:
    """The first 16 hex digits of the SHA-256 of the path's float64 bytes ("" without a path): two runs
    found the same path exactly when these agree."""
    if path is None:
        return ""
    return hashlib.sha256(np.ascontiguousarray(path, dtype=np.float64).tobytes()).hexdigest()[:16]


def learned_in(task, learned_dir: Path) -> LearnedConstraints:
    """``learned_dir/<paper task>/learned.json``: a transfer task uses its paper task's constraints."""
    return learned_for_task(task, Path(learned_dir) / task.learn_task.name).constraints


def planned_trajectory(task, learned: LearnedConstraints, seed: int = 0, timeout_s: float = 60.0) -> Trajectory | None:
    """The default method's path for ``task`` (planning seed ``seed``), retimed with toppra; None when no
    path was found. (The run also re-validates the retimed samples against the path; this does not.)"""
    c = pb.connect(pb.DIRECT)
    try:
        tp = plan_task(task, learned, cfg=CBiRRTConfig(timeout_s=timeout_s), seed=seed, client=c)
        if tp.result.status is not PlanStatus.SUCCESS:
            return None
        L = tp.scene.robot.limits
        return retime(tp.result.path, L.velocity, RetimeConfig(), lower=L.lower, upper=L.upper, continuous=L.continuous,
                      accel_limits=L.acceleration)
    finally:
        pb.disconnect(c)


def check_cost_us(prob, n: int = 200) -> float:
    """The raw cost of one collision check at the start configuration (the breakdown's baseline)."""
    t0 = time.perf_counter()
    for _ in range(n):
        prob.checker.in_collision(prob.q_start)
    return round((time.perf_counter() - t0) / n * 1e6, 1)


def machine_label() -> str:
    return f"{platform.node()} {platform.processor() or platform.machine()} {mp.cpu_count()} cores"


def breakdown(df: pd.DataFrame) -> pd.DataFrame:
    """Per task and method, over the solved trials: median planning time, and the share of all planning
    time spent in collision checks, clearance queries, projection and IK, with the raw cost of one check
    (measured beside each trial) against its cost inside the planner."""
    ok = df[df["status"] == PlanStatus.SUCCESS.value]
    if "robot" not in ok:
        ok = ok.assign(robot="pr2")
    rows = []
    for (robot, task, method), d in ok.groupby(["robot", "task", "method"], sort=False):
        T = float(d["time_s"].sum())
        rows.append({"robot": robot, "task": task, "method": method, "n": len(d), "median_s": float(d["time_s"].median()),
                     "checks_share": float(d["check_time_s"].sum()) / T,
                     "clearance_share": float(d["clearance_time_s"].sum()) / T,
                     "projection_share": float(d["projection_time_s"].sum()) / T,
                     "ik_share": float(d["ik_time_s"].sum()) / T,
                     # planning time over the time inside PyBullet's queries (checks and clearance)
                     "time_over_queries": T / max(float(d["check_time_s"].sum()) + float(d["clearance_time_s"].sum()), 1e-9),
                     "median_checks": float(d["collision_checks"].median()),
                     "raw_check_us": float(d["check_cost_us"].median()),
                     "check_us_in_planner": 1e6 * float(d["check_time_s"].sum()) / max(float(d["collision_checks"].sum()), 1.0)})
    return pd.DataFrame(rows)


def breakdown_markdown(b: pd.DataFrame) -> str:
    lines = ["| robot | task | method | solved | median s | checks | clearance queries | planning / queries | projection "
             "| IK | median checks | raw check us | check us in planner |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in b.itertuples():
        lines.append(f"| {r.robot} | {r.task} | {r.method} | {r.n} | {r.median_s:.2f} | {r.checks_share:.0%} | "
                     f"{r.clearance_share:.0%} | {r.time_over_queries:.1f}x | {r.projection_share:.0%} | {r.ik_share:.0%} | "
                     f"{r.median_checks:.0f} | "
                     f"{r.raw_check_us:.0f} | {r.check_us_in_planner:.0f} |")
    return "\n".join(lines) + "\n"
