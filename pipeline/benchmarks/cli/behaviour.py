"""Compare two runs of the same commands at two commits (learned constraints, planning paths, end-to-end
metrics); see :mod:`pipeline.benchmarks.behaviour` for the commands that make each run. Exit 0 when the
behaviour is the same, 1 when it differs, 2 on bad arguments."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.behaviour import compare_runs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before", type=Path, metavar="BEFORE")
    ap.add_argument("after", type=Path, metavar="AFTER")
    ap.add_argument("--label", default="", help="what the two runs are (commits), written into the result")
    ap.add_argument("--out", type=Path, default=None, help="write the comparison here (JSON)")
    a = ap.parse_args(argv)
    for d in (a.before, a.after):
        if not (d / "learned").is_dir() or not (d / "bench" / "trials.parquet").is_file() or not (d / "exec.csv").is_file():
            print(f"error: {d}: not a run folder (learned/, bench/trials.parquet, exec.csv)", file=sys.stderr)
            return 2
    r = {"label": a.label, **compare_runs(a.before, a.after)}
    if a.out is not None:
        atomic_write_text(a.out, json.dumps(r, indent=1) + "\n")
    p = r["planning"]
    n_same = sum(v == "identical" for v in r["execution"].values())
    print(f"learned: {', '.join(f'{k} {v}' for k, v in r['learned'].items())}")
    print(f"planning: {p['identical_paths']}/{p['trials']} paths identical (solved {p['solved_before']} -> {p['solved_after']})")
    print(f"execution: {n_same}/{len(r['execution'])} runs with identical metrics")
    print("the same behaviour" if r["same"] else "the behaviour differs")
    return 0 if r["same"] else 1
