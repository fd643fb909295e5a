"""Time the README's main command from start to exit, cold (an empty user cache, as on a fresh machine)
and warm (the cache the cold run filled); writes results/main_command.json."""
from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.main_command import main_command_runs
from pipeline.core.sources import git_commit
from tasks import TASK_NAMES


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--task", default="hang_tire")
    ap.add_argument("--pairs", type=int, default=3, help="cold-then-warm pairs of runs (default 3)")
    ap.add_argument("--out", type=Path, default=Path("results/main_command.json"))
    a = ap.parse_args(argv)
    if a.task not in TASK_NAMES:
        ap.error(f"--task: unknown task {a.task!r}")
    if a.pairs < 1:
        ap.error("--pairs takes a positive number")

    def show(r):
        print(f"{r['kind']:4s} run {r['pair']}: {r['wall_s']:.1f} s wall, exit {r['exit_code']}, "
              f"stages {r['timings_s']}", flush=True)

    rows = main_command_runs(a.task, a.pairs, show)
    med = {k: statistics.median(r["wall_s"] for r in rows if r["kind"] == k) for k in ("cold", "warm")}
    out = {"command": f"python scripts/run_task.py {a.task}", "commit": git_commit(), "machine": machine_info(),
           "cold_median_wall_s": med["cold"], "warm_median_wall_s": med["warm"],
           "all_succeeded": all(r["success"] and r["exit_code"] == 0 for r in rows), "runs": rows}
    atomic_write_text(a.out, json.dumps(out, indent=1) + "\n")
    print(f"cold median {med['cold']:.1f} s, warm median {med['warm']:.1f} s; wrote {a.out}")
    return 0 if out["all_succeeded"] else 1
