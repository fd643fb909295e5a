"""Plan a task with the learned constraints (or a baseline) and validate the path.

Writes DIR/path.npz (the joint path, (N, 7)) and DIR/plan.json (status, reason, timings, statistics,
validation) and prints one summary line. Exit code 0 on a validated path, 1 when planning fails, 2 on bad
input. Without --learned, the constraints come from the stage cache (learned first if not cached)."""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from tasks import TASK_NAMES, resolve_task, with_demo_endpoints
from pipeline.learning.cache import LearnSettings, learned_for_task
from pipeline.learning.demonstration import load_demonstration
from pipeline.core.errors import PipelineError, PlanningError
from pipeline.core.pose_scope import POSE_SCOPE_HELP, POSE_SCOPES
from pipeline.plan_stage import plan_summary, plan_task, write_plan
from pipeline.planning import CBiRRTConfig, PlanStatus
from pipeline.planning.api import DEFAULT_METHOD, METHODS

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-plan", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", metavar="TASK", help=f"a task file or a built-in task: {', '.join(TASK_NAMES)}")
    ap.add_argument("--method", choices=METHODS, default=str(DEFAULT_METHOD), help=f"default {DEFAULT_METHOD}")
    ap.add_argument("--pose-constraint", choices=POSE_SCOPES, default=None, help=POSE_SCOPE_HELP)
    ap.add_argument("--robot", default=None, help="a built-in robot's name or a robot file (default: the task "
                    "file's [robot])")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout-s", type=float, default=180.0, help="planning time limit (default 180 s)")
    ap.add_argument("--learned", type=Path, default=None, metavar="DIR", help="folder with learned.json "
                    "(from scripts/learn.py); default: the stage cache")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    a = ap.parse_args(argv)
    if a.timeout_s <= 0:
        ap.error("--timeout-s must be positive")
    cfg = replace(CBiRRTConfig(), timeout_s=a.timeout_s)
    try:
        task = resolve_task(a.task).for_robot_ref(a.robot)
        got = learned_for_task(task, a.learned, LearnSettings(seed=a.seed))
        grasp = load_demonstration(task).T_tool_object if task.T_tool_object is None else None
        task = with_demo_endpoints(task, got.constraints.T_ref_obj, grasp)
        print(f"{task.name}: learned constraints {got.how}", flush=True)
        tp = plan_task(task, got.constraints, a.method, cfg, seed=a.seed, pose_scope=a.pose_constraint)
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1 if isinstance(e, PlanningError) else 2  # unreachable: 1; bad input: 2
    res = tp.result
    write_plan(a.out, task, tp, a.seed, cfg)
    print(plan_summary(task.name, res) + f"; wrote {a.out}/plan.json" + (", path.npz" if res.path is not None else ""))
    return 0 if res.status is PlanStatus.SUCCESS else 1  # not_applicable and failure: 1
