"""Long mutation-fuzzing campaign of ``python -m mocap_io`` (not run in CI).

Every case must end in exit 0 with a correct canonical CSV, or exit 2 with one error line and no output.
Counts go to ``--out`` (JSON, written atomically) with the seed, commit and machine; findings are listed
with their mutation and message, and the cases that found them are kept under ``--keep`` to reproduce.

    python scripts/fuzz_mocap.py --cases 5000 --seed 0 --out results/mocap_io/fuzz.json
"""
from __future__ import annotations

import argparse
from collections import Counter
import json
from pathlib import Path
import platform
import tempfile
import time

import numpy as np
from tqdm import tqdm

from mocap_io.atomic import atomic_write_text
from pipeline.core.sources import git_commit
from pipeline.benchmarks.mocap_fuzz import judge, mutate, sources
from pipeline.benchmarks.mocap_fuzz_binary import BINARY_KINDS, mutate_binary

ROOT = Path(__file__).resolve().parents[3]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", type=int, default=5000, help="number of mutated files (default 5000)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the mutations (default 0)")
    ap.add_argument("--data", type=Path, default=ROOT / "tests" / "data", help="real exports to mutate")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "mocap_io" / "fuzz.json")
    ap.add_argument("--keep", type=Path, default=None, help="folder for the files of the findings")
    ap.add_argument("--binary-share", type=float, default=0.3,
                    help="share of the cases that are ROS bags and C3D files (default 0.3)")
    a = ap.parse_args(argv)
    if a.cases < 1:
        ap.error("--cases must be at least 1")
    rng = np.random.default_rng(a.seed)
    counts: Counter = Counter()
    per_op: Counter = Counter()
    findings = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        srcs = sources(a.data, rng, tmp)
        for k in tqdm(range(a.cases), desc="fuzz", unit="case", disable=None):
            if rng.random() < a.binary_share:
                case = mutate_binary(rng, tmp)
                name = case.name
            else:
                name, text, n_bodies = srcs[int(rng.integers(len(srcs)))]
                case = mutate(name, text, rng, n_bodies)
            command = "info" if rng.random() < 0.2 else "convert"
            v = judge(case, tmp, command)
            counts[v.kind] += 1
            for op in set(case.ops):
                per_op[op] += 1
            if not v.ok:
                findings.append({"case": k, "source": name, "command": command, "ops": list(case.ops),
                                 "args": list(case.args), "kind": v.kind, "detail": v.detail})
                if a.keep:
                    a.keep.mkdir(parents=True, exist_ok=True)
                    (a.keep / f"case{k}_{name}").write_bytes(case.data)
    elapsed = time.perf_counter() - t0
    report = {
        "cases": a.cases, "seed": a.seed, "commit": git_commit(), "machine": f"{platform.node()} {platform.machine()} "
        f"{platform.processor() or ''}".strip(), "python": platform.python_version(), "seconds": round(elapsed, 1),
        "tracebacks": counts["traceback"], "warnings": counts["warning"], "wrong_exit0_outputs": counts["wrong-output"],
        "bad_error_lines": counts["bad-error"], "left_outputs": counts["left-output"],
        "exit0": counts["exit0"], "exit2": counts["exit2"], "cases_per_mutation": dict(sorted(per_op.items())),
        "binary_share": a.binary_share, "sources": [s for s, _, _ in srcs] + [n for n, _, _ in BINARY_KINDS],
        "findings": findings[:200],
    }
    atomic_write_text(a.out, json.dumps(report, indent=2) + "\n")
    bad = len(findings)
    print(f"{a.cases} cases in {elapsed:.0f} s: {counts['exit0']} exit 0, {counts['exit2']} exit 2, {bad} findings "
          f"({counts['traceback']} tracebacks, {counts['warning']} warnings, {counts['wrong-output']} wrong outputs, "
          f"{counts['bad-error']} bad error lines, {counts['left-output']} left outputs); wrote {a.out}")
    return 1 if bad else 0

