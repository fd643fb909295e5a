"""Speed and memory of ``python -m mocap_io convert`` and ``mocap_io.read`` on a 10-body, 10-minute Motive take
at 240 Hz, against a bare ``pandas.read_csv`` of the same file, each in its own process, alternating (the
order rotates from one repeat to the next), best and median of ``--repeats``. Writes ``--out`` (JSON) with
the ratios, the seed, the commit and the machine.

    python scripts/bench_mocap_io.py --out results/mocap_io/speed.json
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import tempfile

import numpy as np

from mocap_io.atomic import atomic_write_text
from pipeline.core.sources import git_commit
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.mocap_speed import MEASUREMENTS, make_take, measure

ROOT = Path(__file__).resolve().parents[3]
BARE = "pandas.read_csv (bare)"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=10.0, help="length of the take (default 10)")
    ap.add_argument("--bodies", type=int, default=10, help="rigid bodies (default 10)")
    ap.add_argument("--repeats", type=int, default=9, help="runs of each measurement (default 9)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "mocap_io" / "speed.json")
    a = ap.parse_args(argv)
    if a.minutes <= 0 or a.bodies < 1 or a.repeats < 1:
        ap.error("--minutes, --bodies and --repeats must be positive")
    with tempfile.TemporaryDirectory() as d:
        take = Path(d) / "long_take.csv"
        print(f"writing a {a.bodies}-body, {a.minutes:g}-minute take at 240 Hz ...", flush=True)
        make_take(take, np.random.default_rng(a.seed), n_bodies=a.bodies, minutes=a.minutes)
        size_mb = take.stat().st_size / 1e6
        runs: dict[str, list[dict]] = {k: [] for k in MEASUREMENTS}
        out_mb = float("nan")
        names = list(MEASUREMENTS)
        for r in range(a.repeats):
            for name in names[r % len(names):] + names[:r % len(names)]:  # rotated: no measurement always first
                res = measure(name, take, Path(d) / "poses.csv")
                runs[name].append(res)
                if (Path(d) / "poses.csv").exists():
                    out_mb = (Path(d) / "poses.csv").stat().st_size / 1e6
                print(f"run {r + 1}: {name:24s} work {res['work_s']:6.2f} s, process {res['process_s']:6.2f} s, "
                      f"peak {res['peak_rss_mb']:6.0f} MB", flush=True)
    best = {k: {"work_s": min(x["work_s"] for x in v), "process_s": min(x["process_s"] for x in v),
                "peak_rss_mb": min(x["peak_rss_mb"] for x in v)} for k, v in runs.items()}
    med = {k: {f: float(np.median([x[f] for x in v])) for f in ("work_s", "process_s", "peak_rss_mb")}
           for k, v in runs.items()}
    ratios = {k: {"work_time": best[k]["work_s"] / best[BARE]["work_s"],
                  "work_time_median": med[k]["work_s"] / med[BARE]["work_s"],
                  "process_time": best[k]["process_s"] / best[BARE]["process_s"],
                  "peak_memory": best[k]["peak_rss_mb"] / best[BARE]["peak_rss_mb"]} for k in MEASUREMENTS if k != BARE}
    report = {"take": {"format": "Motive 1.23", "bodies": a.bodies, "minutes": a.minutes, "rate_hz": 240,
                       "frames": int(round(a.minutes * 60 * 240)), "file_mb": round(size_mb, 1),
                       "canonical_csv_mb": round(out_mb, 1)},
              "seed": a.seed, "commit": git_commit(), "machine": {"cpu": machine_info()["cpu"], "cores": os.cpu_count(),
                                                               "python": platform.python_version()},
              "repeats": a.repeats, "best": best, "median": med, "ratios_to_bare_read_csv": ratios, "runs": runs,
              "target": "convert and read at most 3x the time and 3x the peak memory of the bare read_csv"}
    atomic_write_text(a.out, json.dumps(report, indent=2) + "\n")
    for k, v in ratios.items():
        print(f"{k}: {v['work_time']:.2f}x the bare read's time, best against best ({v['work_time_median']:.2f}x "
              f"median against median, {v['process_time']:.2f}x as whole processes), {v['peak_memory']:.2f}x its "
              "peak memory")
    print(f"wrote {a.out}")
    ok = all(v["work_time"] <= 3 and v["peak_memory"] <= 3 for v in ratios.values())
    return 0 if ok else 1

