"""Planning robustness over learning seeds: the default method on every task, for each learning seed's
constraints (DIR/<task>-s<k>-toppra/learned.json, as `bench_execution.py --runs DIR` leaves them) and
several planning seeds. Writes one CSV row per plan (atomically, at the end) and prints a line per plan.
Exit code 0 when every plan ran, 2 on bad arguments or a missing learned.json."""
from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path
import sys

from pipeline.core.bullet import pb
from mocap_io.atomic import atomic_write_text
from pipeline.core.sources import git_commit
from pipeline.learning.learn import load_learned
from pipeline.plan_stage import plan_task
from pipeline.planning import CBiRRTConfig
from pipeline.benchmarks.execution import bench_run_dir
from tasks import TASK_NAMES, build_scene, get_task


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=Path, default=Path("runs/bench"), metavar="DIR",
                    help="bench_execution's artefact folder (default runs/bench)")
    ap.add_argument("--learning-seeds", type=int, default=5)
    ap.add_argument("--plan-seeds", type=int, default=5)
    ap.add_argument("--timeout-s", type=float, default=60.0)
    ap.add_argument("--out", type=Path, required=True, metavar="FILE.csv")
    a = ap.parse_args(argv)
    if a.learning_seeds < 1 or a.plan_seeds < 1 or a.timeout_s <= 0:
        ap.error("--learning-seeds and --plan-seeds must be >= 1, --timeout-s positive")

    files = {(t, k): bench_run_dir(a.runs, t, k, "toppra") / "learned.json"
             for t in TASK_NAMES for k in range(a.learning_seeds)}
    missing = [str(f) for f in files.values() if not f.exists()]
    if missing:
        print(f"error: {len(missing)} learned.json missing, first {missing[0]} (run bench_execution.py "
              f"--seeds {a.learning_seeds} --runs {a.runs})", file=sys.stderr)
        return 2



    cfg = CBiRRTConfig(timeout_s=a.timeout_s)
    rows, commit = [], git_commit()
    for t in TASK_NAMES:
        task = get_task(t)
        c = pb.connect(pb.DIRECT)
        try:
            scene = build_scene(task, c, with_robot=True)
            for k in range(a.learning_seeds):
                learned = load_learned(files[(t, k)])
                for s in range(a.plan_seeds):
                    res = plan_task(task, learned, cfg=cfg, seed=s, scene=scene).result
                    rows.append({"task": t, "learn_seed": k, "plan_seed": s, "status": res.status,
                                 "time_s": round(res.time_s, 3), "reason": res.reason or "", "commit": commit})
                    print(f"{t} learned s{k} plan s{s}: {res.status} {res.time_s:.2f} s", flush=True)
        finally:
            pb.disconnect(c)
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(a.out, buf.getvalue())
    ok = sum(r["status"] == "success" for r in rows)
    print(f"{ok}/{len(rows)} solved; wrote {a.out}")
    return 0

