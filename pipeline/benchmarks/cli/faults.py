"""Model errors between planning and execution: success, jams, penetration, forces and final errors per
task and condition (reference body shifted or turned, object off its grasp). Writes DIR/faults.csv and
DIR/table.md."""
from __future__ import annotations

import argparse
import io
from pathlib import Path

import pandas as pd

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.faults import FaultConfig, fault_rows
from pipeline.sources import git_commit
from tasks import TASK_NAMES


def _table(df: pd.DataFrame) -> str:
    g = df.groupby(["task", "kind", "size"], sort=False)
    t = g.agg(runs=("success", "size"), success=("success", "sum"), jams=("jam", "sum"),
              max_penetration_mm=("max_penetration_mm", "max"), max_force_moving_n=("max_force_moving_n", "max"),
              exploded=("exploded", "sum")).reset_index()
    lines = ["| task | error | size | success | jam (stopped) | max penetration mm | max force moving N | blew up |",
             "|---|---|---|---|---|---|---|---|"]
    unit = {"shift": "mm", "turn": "deg", "grasp": "mm", "none": ""}
    for r in t.itertuples():
        lines.append(f"| {r.task} | {r.kind} | {r.size:g} {unit[r.kind]} | {r.success}/{r.runs} | {r.jams} | "
                     f"{r.max_penetration_mm:.2f} | {r.max_force_moving_n:.0f} | {r.exploded} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", default="all", help="'all' or comma-separated task names")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--axes", default="xyz", help="reference-body shift axes (default xyz)")
    ap.add_argument("--learned", type=Path, default=Path("results/learned"), metavar="DIR")
    ap.add_argument("--out", type=Path, default=Path("results/faults"), metavar="DIR")
    a = ap.parse_args(argv)
    tasks = list(TASK_NAMES) if a.tasks == "all" else [t.strip() for t in a.tasks.split(",")]
    for t in tasks:
        if t not in TASK_NAMES:
            ap.error(f"--tasks: unknown task {t!r}")
    cfg = FaultConfig(seeds=tuple(range(a.seeds)), axes=tuple("xyz".index(c) for c in a.axes))
    rows = []
    for t in tasks:
        rows += fault_rows(t, cfg, a.learned, progress=lambda r: print(
            f"{r['task']} s{r['seed']} {r['kind']} {r['size']:g} {r['axis']}: "
            f"{'success' if r['success'] else ('jam' if r['jam'] else 'FAILED')}", flush=True))
    df = pd.DataFrame(rows)
    df["commit"] = git_commit()
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    atomic_write_text(a.out / "faults.csv", buf.getvalue())
    atomic_write_text(a.out / "table.md", "# Model errors between planning and execution\n\n"
                      f"Seeds 0-{a.seeds - 1}, shift axes {a.axes}, commit {git_commit()}.\n\n" + _table(df))
    print(_table(df))
    return 0
