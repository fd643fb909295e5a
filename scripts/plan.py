#!/usr/bin/env python3
"""Plan a task with the learned constraints (or a baseline) and validate the path.

Writes DIR/path.npz (the joint path, (N, 7)) and DIR/plan.json (status, reason, timings, statistics,
validation) and prints one summary line. Exit code 0 on a validated path, 1 when planning fails, 2 on bad
input. Without --learned, the constraints are learned first from the task's demonstration."""
import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    from pipeline.planning.api import DEFAULT_METHOD, METHODS
    from tasks import TASK_NAMES

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", choices=TASK_NAMES, metavar="TASK", help=f"one of: {', '.join(TASK_NAMES)}")
    ap.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD, help=f"default {DEFAULT_METHOD}")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout-s", type=float, default=180.0, help="planning time limit (default 180 s)")
    ap.add_argument("--learned", type=Path, default=None, metavar="DIR", help="folder with learned.json "
                    "(from scripts/learn.py); default: learn now")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    a = ap.parse_args()
    if a.timeout_s <= 0:
        ap.error("--timeout-s must be positive")

    from dataclasses import replace

    from pipeline.errors import PipelineError
    from pipeline.planning import CBiRRTConfig
    from pipeline.planning.runner import learned_for_task, plan_summary, plan_task, write_plan
    from tasks import get_task

    task = get_task(a.task)
    cfg = replace(CBiRRTConfig(), timeout_s=a.timeout_s)
    try:
        if a.learned is None:
            print(f"learning {a.task}'s constraints from its demonstration ...", flush=True)
        learned = learned_for_task(task, a.learned, seed=a.seed)
        res, info = plan_task(task, learned, a.method, cfg, seed=a.seed)
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    write_plan(a.out, task, res, info, a.seed, cfg)
    print(plan_summary(a.task, res) + f"; wrote {a.out}/plan.json" + (", path.npz" if res.path is not None else ""))
    return 0 if res.status == "success" else 1  # not_applicable and failure: 1


if __name__ == "__main__":
    sys.exit(main())
