"""The keyed disk cache against joblib.Memory: the key and a hit, per call, in one run."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.diskcache import diskcache_benchmark
from pipeline.benchmarks.machine import machine_info
from pipeline.core.sources import git_commit


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=300)
    ap.add_argument("--out", type=Path, default=Path("results/diskcache.json"))
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be at least 1")
    r = {**diskcache_benchmark(a.repeats), "commit": git_commit(), "machine": machine_info()}
    atomic_write_text(a.out, json.dumps(r, indent=1) + "\n")
    m, q = r["median_s"], r["joblib_over_ours"]
    print(f"{r['mesh']} ({r['vertices']} vertices): key {m['key_ours'] * 1e6:.0f} us ours, {m['key_joblib'] * 1e6:.0f} us "
          f"joblib ({q['key']:.1f}x); hit {m['hit_ours'] * 1e3:.2f} ms ours, {m['hit_joblib'] * 1e3:.2f} ms joblib "
          f"({q['hit']:.2f}x); wrote {a.out}")
    return 0
