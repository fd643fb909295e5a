"""End-to-end benchmark: run_task for tasks x seeds (no video), rows to a CSV as runs
finish (resumable), plus the retimed durations of toppra vs ruckig on the same paths."""
from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.paper import cpu_times, steal_share
from pipeline.core.sources import git_commit
from pipeline.benchmarks.execution import bench_run_dir
from pipeline.core.errors import StageError
from pipeline.run import RunConfig, run_task
from tasks import TASK_NAMES, resolve_task

FIELDS = ["robot", "task", "seed", "retimer", "success", "failed_stage", "reason", "demonstration_s", "learn_s", "plan_s",
          "retime_s", "execute_s", "total_s", "trajectory_s", "v_ratio", "a_ratio", "goal_error_mm", "goal_error_deg",
          "rest_error_mm", "rest_displacement_mm", "max_penetration_mm", "penetration_moving_mm", "penetration_holding_mm",
          "penetration_released_mm", "max_tilt_deg", "max_tracking_error_rad", "duration_ratio", "path_ratio",
          "cpu_steal", "commit"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", default="all")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--retimers", default="toppra", help="comma-separated: toppra,ruckig")
    ap.add_argument("--robots", default="pr2", help="comma-separated robots that each run every task (default pr2)")
    ap.add_argument("--out", type=Path, default=Path("results/execution.csv"))
    ap.add_argument("--runs", type=Path, default=Path("runs/bench"), help="folder for the runs' artefacts")
    a = ap.parse_args(argv)
    tasks = list(TASK_NAMES) if a.tasks == "all" else a.tasks.split(",")
    rows = list(csv.DictReader(open(a.out))) if a.out.exists() else []
    for r in rows:
        r["robot"] = r.get("robot") or "pr2"  # rows from before robots were a column
    done = {(r["robot"], r["task"], int(r["seed"]), r["retimer"]) for r in rows}
    for robot in a.robots.split(","):
        for t in tasks:
            task = resolve_task(t).for_robot(robot)
            for s in range(a.seeds):
                for rt in a.retimers.split(","):
                    if (robot, t, s, rt) in done:
                        continue
                    out = bench_run_dir(a.runs, t if robot == "pr2" else f"{t}-{robot}", s, rt)
                    row = {"robot": robot, "task": t, "seed": s, "retimer": rt}
                    c0 = cpu_times()
                    try:
                        rep = run_task(task, out, RunConfig(seed=s, retimer=rt, video=False), say=lambda *_: None)
                    except StageError:
                        pass
                    rep = json.loads((out / "report.json").read_text())
                    m = rep.get("execution", {}).get("metrics", {})
                    lr = (rep.get("retiming") or {}).get("limit_ratios") or {}
                    ts = rep["timings_s"]
                    row.update(success=rep["success"], failed_stage=rep["failed_stage"], reason=(rep["reason"] or "")[:200],
                               demonstration_s=ts.get("demonstration"), learn_s=ts.get("learn"), plan_s=ts.get("plan"),
                               retime_s=ts.get("retime"), execute_s=ts.get("execute"), total_s=ts.get("total"),
                               trajectory_s=(rep.get("retiming") or {}).get("duration_s"), v_ratio=lr.get("velocity"),
                               a_ratio=lr.get("acceleration"), goal_error_mm=m.get("goal_error_mm"),
                               goal_error_deg=m.get("goal_error_deg"), rest_error_mm=m.get("rest_error_mm"),
                               rest_displacement_mm=m.get("rest_displacement_mm"),
                               max_penetration_mm=m.get("max_penetration_mm"),
                               **{f"penetration_{ph}_mm": (m.get("penetration_mm_by_phase") or {}).get(ph)
                                  for ph in ("moving", "holding", "released")},
                               max_tilt_deg=m.get("max_tilt_deg"),
                               max_tracking_error_rad=m.get("max_tracking_error_rad"),
                               **{k: (rep.get("motion") or {}).get(k) for k in ("duration_ratio", "path_ratio")},
                               cpu_steal=steal_share(c0, cpu_times()), commit=git_commit())
                    rows.append(row)
                    buf = io.StringIO()
                    w = csv.DictWriter(buf, fieldnames=FIELDS)
                    w.writeheader()
                    w.writerows(rows)
                    atomic_write_text(a.out, buf.getvalue())
                    print(f"{robot} {t} seed {s} {rt}: {'success' if row['success'] else 'FAILED ' + str(row['failed_stage']) + ': ' + row['reason']} "
                          f"(total {row['total_s']} s, trajectory {row['trajectory_s']} s)", flush=True)
    return 0

