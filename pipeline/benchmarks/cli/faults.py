"""Model errors between planning and execution: success, jams, penetration, forces and final errors per
task and condition (reference body shifted or turned, object off its grasp). Writes DIR/faults.csv,
DIR/table.md and DIR/run.json."""
from __future__ import annotations

import argparse
import io
import json
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import pandas as pd
from tqdm import tqdm

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.faults import FaultConfig, fault_rows
from pipeline.benchmarks.machine import machine_info
from pipeline.core.sources import git_commit
from tasks import TASK_NAMES

UNIT = {"shift": "mm", "turn": "deg", "grasp": "mm", "none": ""}


def _table(df: pd.DataFrame) -> str:
    g = df.groupby(["task", "kind", "size"], sort=False)
    t = g.agg(runs=("success", "size"), success=("success", "sum"), jams=("jam", "sum"),
              max_penetration_mm=("max_penetration_mm", "max"), max_force_moving_n=("max_force_moving_n", "max"),
              offset=("compliance_offset_mm", "max"), exploded=("exploded", "sum")).reset_index()
    t["other"] = t.runs - t.success - t.jams
    lines = ["| task | error | size | success | jam, stopped | other failure | max penetration mm | "
             "max force moving N | max compliance offset mm | blew up |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in t.itertuples():
        lines.append(f"| {r.task} | {r.kind} | {r.size:g} {UNIT[r.kind]} | {r.success}/{r.runs} | {r.jams} | "
                     f"{r.other} | {r.max_penetration_mm:.2f} | {r.max_force_moving_n:.0f} | {r.offset:.2f} | "
                     f"{r.exploded} |")
    return "\n".join(lines) + "\n"


def _summary(df: pd.DataFrame) -> str:
    """One line per task: the counts over every condition."""
    lines = ["| task | runs | success | jam, stopped | other failure | max penetration mm | blew up |",
             "|---|---|---|---|---|---|---|"]
    for task, d in df.groupby("task", sort=False):
        lines.append(f"| {task} | {len(d)} | {int(d.success.sum())} | {int(d.jam.sum())} | "
                     f"{int((~d.success & ~d.jam).sum())} | {d.max_penetration_mm.max():.2f} | {int(d.exploded.sum())} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", default="all", help="'all' or comma-separated task names")
    ap.add_argument("--seeds", type=int, default=5, help="planning seeds 0..N-1 (default 5)")
    ap.add_argument("--axes", default="xyz", help="axes of the shifts, turns and grasp offsets (default xyz)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--learned", type=Path, default=Path("results/learned"), metavar="DIR")
    ap.add_argument("--out", type=Path, default=Path("results/faults"), metavar="DIR")
    a = ap.parse_args(argv)
    tasks = list(TASK_NAMES) if a.tasks == "all" else [t.strip() for t in a.tasks.split(",")]
    for t in tasks:
        if t not in TASK_NAMES:
            ap.error(f"--tasks: unknown task {t!r}")
    if a.seeds < 1 or a.jobs < 1 or not a.axes or set(a.axes) - set("xyz"):
        ap.error("--seeds and --jobs take a positive number, --axes letters of xyz")
    cfg = FaultConfig(seeds=tuple(range(a.seeds)), axes=tuple("xyz".index(c) for c in a.axes))
    units = [(t, s) for t in tasks for s in cfg.seeds]
    rows, t0 = [], time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as pool, tqdm(total=len(units), unit="plan", desc="faults", disable=None) as bar:
        futs = [pool.submit(fault_rows, t, s, cfg, a.learned) for t, s in units]
        for f in as_completed(futs):
            rows += f.result()
            bar.update()
    order = {t: i for i, t in enumerate(tasks)}
    df = pd.DataFrame(rows).sort_values(["task", "seed"], key=lambda c: c.map(order) if c.name == "task" else c,
                                         kind="stable")
    commit = git_commit()
    df["commit"] = commit
    buf = io.StringIO()
    df.to_csv(buf, index=False)
    atomic_write_text(a.out / "faults.csv", buf.getvalue())
    head = (f"# Model errors between planning and execution\n\nPlanning seeds 0-{a.seeds - 1}, axes {a.axes}, "
            f"commit {commit}, {machine_info()['cpu']} ({machine_info()['cores']} cores).\n\n")
    atomic_write_text(a.out / "table.md", head + "## Per task\n\n" + _summary(df) + "\n## Per condition\n\n" + _table(df))
    atomic_write_text(a.out / "run.json", json.dumps({"commit": commit, "machine": machine_info(), "tasks": tasks,
                                                      "seeds": list(cfg.seeds), "axes": a.axes, "jobs": a.jobs,
                                                      "wall_s": round(time.perf_counter() - t0, 1)}, indent=2) + "\n")
    print(_summary(df))
    return 0
