"""Is the behaviour the same? Two runs of the same commands, at two commits, compared: the learned
constraints of the paper tasks (``learned/<task>/learned.json``, every key but ``meta`` and ``timings_s``,
to the bit), the planning paths of the benchmark (``bench/trials.parquet``, ``path_sha`` per robot, task,
method and seed) and the end-to-end metrics (``exec.csv``, every column but the timings and the commit).

The runs are made by, in each checkout::

    python scripts/learn.py TASK --out OUT/learned/TASK            # each paper task
    python scripts/benchmark.py --methods cbirrt-guiding-pose --trials 50 --learned OUT/learned --out OUT/bench
    python scripts/bench_execution.py --seeds 1 --out OUT/exec.csv --runs OUT/runs
"""
from __future__ import annotations

import csv
import json
from pathlib import Path

import pandas as pd

__all__ = ["compare_runs", "TIMING_COLUMNS"]

#: end-to-end columns that measure time, or name the commit: they differ between any two runs
TIMING_COLUMNS = {"demonstration_s", "learn_s", "plan_s", "retime_s", "execute_s", "total_s", "cpu_steal", "commit"}


def _learned(a: Path, b: Path) -> dict:
    out = {}
    for fa in sorted(a.glob("*/learned.json")):
        task = fa.parent.name
        fb = b / task / "learned.json"
        da, db = json.loads(fa.read_text()), json.loads(fb.read_text()) if fb.exists() else None
        if db is None:
            out[task] = "missing after"
            continue
        keys = sorted((set(da) | set(db)) - {"meta", "timings_s"})
        diff = [k for k in keys if da.get(k) != db.get(k)]
        out[task] = "identical" if not diff else f"differs in {', '.join(diff)}"
    return out


def _paths(a: Path, b: Path) -> dict:
    key = ["robot", "task", "method", "seed"]
    ta, tb = pd.read_parquet(a), pd.read_parquet(b)
    m = ta[key + ["path_sha", "status"]].merge(tb[key + ["path_sha", "status"]], on=key, how="outer",
                                               suffixes=("_before", "_after"))
    same = m["path_sha_before"] == m["path_sha_after"]
    return {"trials": len(m), "identical_paths": int(same.sum()), "solved_before": int((m.status_before == "success").sum()),
            "solved_after": int((m.status_after == "success").sum()),
            "differing": [" ".join(map(str, r)) for r in m.loc[~same, key].itertuples(index=False)][:20]}


def _execution(a: Path, b: Path) -> dict:
    def rows(f):
        with open(f, newline="") as fh:
            return {(r["robot"], r["task"], r["seed"], r["retimer"]): r for r in csv.DictReader(fh)}
    ra, rb = rows(a), rows(b)
    out = {}
    for k in sorted(set(ra) | set(rb)):
        if k not in ra or k not in rb:
            out[" ".join(k)] = "missing on one side"
            continue
        diff = [c for c in ra[k] if c not in TIMING_COLUMNS and ra[k][c] != rb[k].get(c)]
        out[" ".join(k)] = "identical" if not diff else f"differs in {', '.join(diff)}"
    return out


def compare_runs(before: Path, after: Path) -> dict:
    """The comparison of two run folders laid out as the module's docstring says."""
    before, after = Path(before), Path(after)
    r = {"learned": _learned(before / "learned", after / "learned"),
         "planning": _paths(before / "bench" / "trials.parquet", after / "bench" / "trials.parquet"),
         "execution": _execution(before / "exec.csv", after / "exec.csv")}
    r["same"] = (all(v == "identical" for v in r["learned"].values())
                 and r["planning"]["identical_paths"] == r["planning"]["trials"]
                 and all(v == "identical" for v in r["execution"].values()))
    return r
