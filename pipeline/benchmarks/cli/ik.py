"""Benchmark the arm IK on random reachable targets (success rate, time per call): the Pinocchio IK against
the numpy chain it replaced and PyBullet's calculateInverseKinematics, measured in the same run."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.ik import ik_benchmark
from pipeline.core.sources import git_commit

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--targets", type=int, default=500, help="number of random reachable targets (default 500)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--robots", default="pr2,panda", help="comma-separated robot names or robot files (default pr2,panda)")
    ap.add_argument("--no-baseline", action="store_true", help="skip PyBullet's IK")
    ap.add_argument("--out", type=Path, default=None, help="write the summary as JSON here")
    a = ap.parse_args(argv)
    if a.targets < 1:
        ap.error("--targets must be at least 1")

    def progress(name, i, n):
        if i == n or i % 50 == 0:
            print(f"\r  {name}: {i}/{n}", end="\n" if i == n else "", flush=True)

    out = {"commit": git_commit(), "robots": {}}
    ok = True
    for name in [s.strip() for s in a.robots.split(",") if s.strip()]:
        print(f"{name}:")
        s = ik_benchmark(a.targets, a.seed, baseline=not a.no_baseline, robot_name=name, progress=progress)
        out["robots"][s["robot"]] = s
        for meth, m in s["methods"].items():
            print(f"  {meth:12s} success {m['success_rate']:.1%}  median {m['median_time_ms']:.2f} ms  mean "
                  f"{m['mean_time_ms']:.2f} ms  p95 {m['p95_time_ms']:.2f} ms  attempts {m['mean_attempts']:.2f}")
        k = s["kinematics"]
        print(f"  FK {k['fk_us']['pinocchio']:.1f} us vs {k['fk_us']['numpy_chain']:.1f} us, Jacobian "
              f"{k['jacobian_us']['pinocchio']:.1f} us vs {k['jacobian_us']['numpy_chain']:.1f} us (numpy chain)")
        print("  median time ratios over Pinocchio: " + ", ".join(f"{m} {r:.1f}x" for m, r in s["speedup_median_time"].items())
              + f"; target met: {s['meets_target']}")
        ok &= s["meets_target"]
        out["machine"] = s["machine"]
    print(f"(seed {a.seed}, commit {out['commit']}, {out['machine']['cpu']})")
    if a.out:
        atomic_write_text(a.out, json.dumps(out, indent=1))
        print(f"wrote {a.out}")
    return 0 if ok else 1
