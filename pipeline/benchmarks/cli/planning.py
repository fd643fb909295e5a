"""Planning benchmark: tasks x methods x seeds. Rows go to --out CSV as trials
finish (re-running skips finished trials); a JSON summary is written beside it."""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import time

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.planning import run_trials, summarize
from pipeline.planning.api import METHODS
from tasks import TASK_NAMES


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", default="all", help="comma-separated task names or 'all'")
    ap.add_argument("--methods", default="cbirrt-guiding-pose", help=f"comma-separated: {', '.join(METHODS)} or 'all'")
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1")
    ap.add_argument("--timeout-s", type=float, default=180.0)
    ap.add_argument("--learned", type=Path, required=True, metavar="DIR", help="DIR/<paper task>/learned.json (scripts/learn.py)")
    ap.add_argument("--out", type=Path, default=Path("results/planning.csv"))
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args(argv)
    tasks = list(TASK_NAMES) if a.tasks == "all" else a.tasks.split(",")
    methods = [m for m in METHODS if m != "race"] if a.methods == "all" else a.methods.split(",")
    for t in tasks:
        if t not in TASK_NAMES:
            ap.error(f"unknown task {t!r}")
    for m in methods:
        if m not in METHODS:
            ap.error(f"unknown method {m!r}")

    t0 = time.time()

    def bar(k, n, row):
        print(f"[{k}/{n}] {row['task']} {row['method']} seed {row['seed']}: {row['status']} {float(row['time_s']):.1f} s "
              f"{row['reason'][:80]}", flush=True)

    rows = run_trials(tasks, methods, list(range(a.seeds)), a.timeout_s, a.learned, a.out, a.workers, bar)
    summ = summarize(rows)
    atomic_write_text(a.out.with_suffix(".summary.json"), json.dumps(summ, indent=1))
    for k, d in summ.items():
        med = "-" if d["median_s"] is None else f"{d['median_s']:.2f}"
        print(f"{k:45s} {d['success']}/{d['n']} solved, median {med} s" + (" (N/A)" if d["not_applicable"] else ""))
    print(f"{time.time() - t0:.0f} s wall")
    return 0

