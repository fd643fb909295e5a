"""Transfer tasks beyond the demonstration (tasks/beyond/): each against one demonstration under the task
and passage scopes and the race, and two demonstrations under the task scope; every seed learns and plans
with itself. Writes OUT (a Markdown table: successes, median planning time, the cup's worst tilt) and OUT
with .csv (one row per plan), atomically, with the commit and the machine. Exit code 0 when every plan ran,
2 on bad arguments."""
from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.transfer_beyond import BEYOND_TASKS, transfer_markdown, transfer_rows
from pipeline.core.sources import git_commit

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1, each learning and planning (default 20)")
    ap.add_argument("--timeout-s", type=float, default=60.0, help="planning time limit per plan (default 60 s)")
    ap.add_argument("--tasks", default=",".join(BEYOND_TASKS), help="comma-separated tasks of tasks/beyond/")
    ap.add_argument("--out", type=Path, default=Path("results/transfer_beyond.md"), metavar="FILE.md")
    a = ap.parse_args(argv)
    tasks = tuple(t.strip() for t in a.tasks.split(",") if t.strip())
    unknown = [t for t in tasks if t not in BEYOND_TASKS]
    if a.seeds < 1 or a.timeout_s <= 0 or unknown or not tasks:
        ap.error(f"--seeds >= 1, --timeout-s > 0, --tasks among {', '.join(BEYOND_TASKS)}"
                 + (f" (unknown: {', '.join(unknown)})" if unknown else ""))
    t0 = time.time()
    rows = transfer_rows(tasks, seeds=range(a.seeds), timeout_s=a.timeout_s, say=lambda s: print(s, flush=True))
    m = machine_info()
    header = (f"# Transfer beyond the demonstration\n\nMade by `python scripts/bench_transfer_beyond.py --seeds "
              f"{a.seeds} --timeout-s {a.timeout_s:g}` at commit {git_commit()} on {m.get('cpu', '?')} "
              f"({m.get('cores', '?')} cores), {time.strftime('%Y-%m-%d')}, in {(time.time() - t0) / 60:.0f} min. "
              f"Seeds 0-{a.seeds - 1}: each learns its constraints with its seed and plans with it. Time: the "
              "median planning time of the successful plans. Tilt: the cup's worst angle from upright along the "
              "successful paths (its limit: 10 deg).\n")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(a.out.with_suffix(".csv"), buf.getvalue())
    atomic_write_text(a.out, transfer_markdown(rows, header))
    print(f"wrote {a.out} and {a.out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
