"""Benchmark learning on the five paper tasks (segments vs the true passage time, learning time, exploration
throughput vs a bare replay of its checks) and the segmentation algorithms vs baselines; writes results/learning.json."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.learning import bench_segmentation, bench_task
from pipeline.core.sources import git_commit
from tasks import PAPER_TASKS


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--tasks", default=",".join(PAPER_TASKS), help="comma-separated paper tasks")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5, help="learning runs per task; the median is reported")
    ap.add_argument("--out", type=Path, default=Path("results/learning.json"))
    a = ap.parse_args(argv)
    rows = []
    for t in a.tasks.split(","):
        r = bench_task(t, a.seed, a.workers, a.repeats)
        rows.append(r)
        print(f"{t:13s} boundary {r['boundary_error_s']:.2f} s from the passage ({r['boundary_error_fraction']:.1%} of "
              f"{r['demo_duration_s']:.1f} s), {len(r['segments'])} segments {r['guiding']}, learning "
              f"{r['learning_time_s']:.2f} s (median of {len(r['learning_times_s'])}), {r['n_checks']} checks, {r['exploration_cpu_per_check_us']:.0f} us/check; "
              f"exploration loop {r['loop_ratio_vs_replay']:.2f}x its bare replay "
              f"({r['replay']['replay_us_per_query']:.0f} us/query), whole run {r['wall_ratio_vs_replay']:.1f}x; "
              f"one contact check {r['raw_check_us']:.0f} us")
    seg = bench_segmentation(a.seed)
    cvx = (f", vs cvxpy ({seg['cvxpy_solver']}) {seg['cvxpy_s'] * 1e3:.0f} ms ({seg['tv_speedup_vs_cvxpy']:.0f}x)"
           if seg.get("cvxpy_s") else " (cvxpy not installed)")
    print(f"tv_denoise {seg['tv_denoise_s'] * 1e3:.2f} ms vs dual QP {seg['baseline_dual_qp_lbfgsb_s'] * 1e3:.0f} ms "
          f"({seg['tv_speedup_vs_qp']:.0f}x){cvx}; fit_staircase k=5 {seg['fit_staircase_k5_s'] * 1e3:.0f} ms vs exhaustive "
          f"{seg['exhaustive_k5_s (extrapolated)']:.0f} s extrapolated ({seg['staircase_speedup_vs_exhaustive']:.0f}x)")
    atomic_write_text(a.out, json.dumps({"seed": a.seed, "workers": a.workers, "repeats": a.repeats, "commit": git_commit(),
                                         "machine": machine_info(),
                                         "tasks": rows, "segmentation": seg}, indent=1))
    print(f"wrote {a.out}")
    return 0

