"""Benchmark the PR2 right-arm IK on random reachable targets (success rate, time per call), with
PyBullet's calculateInverseKinematics as the baseline measured in the same run."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.ik import ik_benchmark


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--targets", type=int, default=500, help="number of random reachable targets (default 500)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-baseline", action="store_true", help="skip PyBullet's IK")
    ap.add_argument("--out", type=Path, default=None, help="write the summary as JSON here")
    a = ap.parse_args(argv)
    if a.targets < 1:
        ap.error("--targets must be at least 1")

    def progress(name, i, n):
        if i == n or i % 50 == 0:
            print(f"\r{name}: {i}/{n}", end="\n" if i == n else "", flush=True)

    s = ik_benchmark(a.targets, a.seed, baseline=not a.no_baseline, progress=progress)
    for name, m in s["methods"].items():
        print(f"{name:9s} success {m['success_rate']:.1%}  mean {m['mean_time_ms']:.1f} ms  median "
              f"{m['median_time_ms']:.1f} ms  p95 {m['p95_time_ms']:.1f} ms  attempts {m['mean_attempts']:.2f}")
    if "speedup_mean_time" in s:
        print(f"time ratio pybullet/ours: {s['speedup_mean_time']:.2f}x   (seed {s['seed']}, {s['machine']['cpu']})")
    if a.out:
        atomic_write_text(a.out, json.dumps(s, indent=1))
        print(f"wrote {a.out}")
    return 0

