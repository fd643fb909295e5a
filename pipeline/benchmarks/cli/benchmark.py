"""The paper's Tables 1-2 and Section 5.3 on Dask: tasks x methods x trials, one Dask task per trial.

Without --scheduler, a LocalCluster with one single-threaded worker per core (or --workers) is started and
shut down here. With --scheduler tcp://HOST:PORT the trials run on that cluster (its workers need this
package installed). Rows go to DIR/trials.parquet as trials finish; rerunning with the same DIR skips the
finished trials. Then DIR/table1.md, table2.md, transfer.md, summary.csv and times.png are written.
Exit code 0 when every trial ran (whatever it found), 1 when interrupted, 2 on bad arguments."""
from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
import sys
import time

from tqdm import tqdm

from pipeline.benchmarks.paper import QUICK, QUICK_BASELINES, BenchmarkConfig, run_benchmark
from pipeline.benchmarks.report import summary_frame, write_reports
from pipeline.core.errors import PipelineError
from tasks import resolve_task
from pipeline.core.pose_scope import POSE_SCOPE_HELP, POSE_SCOPES
from pipeline.planning.api import METHODS


def _list(s: str, known, what: str, ap) -> tuple | None:
    if s == "all":
        return None
    out = tuple(x.strip() for x in s.split(",") if x.strip())
    for x in out:
        if x not in known:
            ap.error(f"--{what}: unknown {what[:-1]} {x!r} (known: {', '.join(known)})")
    return out


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tasks", default="all", help="'all', or comma-separated built-in task names or task files")
    ap.add_argument("--methods", default="all", help="'all' (the paper's four planners and OMPL) or comma-separated: "
                    + ", ".join(METHODS))
    ap.add_argument("--robots", default="pr2", help="comma-separated robots that each do every task (default pr2; "
                    "a task file places each robot)")
    ap.add_argument("--trials", type=int, default=50, help="seeds per task and method (default 50)")
    ap.add_argument("--timeout-s", type=float, default=180.0, help="planning time limit per trial (default 180)")
    ap.add_argument("--seed0", type=int, default=0, help="first seed (default 0)")
    ap.add_argument("--out", type=Path, default=Path("results/benchmark"), metavar="DIR")
    ap.add_argument("--scheduler", default=None, metavar="ADDRESS", help="a running dask scheduler, tcp://HOST:PORT")
    ap.add_argument("--workers", type=int, default=None, help="LocalCluster worker processes (default: one per core)")
    ap.add_argument("--learned", type=Path, default=None, metavar="DIR", help="DIR/<paper task>/learned.json "
                    "instead of learning (or the stage cache)")
    ap.add_argument("--pose-constraint", choices=POSE_SCOPES, default=None, help=POSE_SCOPE_HELP)
    ap.add_argument("--quick", action="store_true", help="a first look in about 10 min on 2 cores: 5 trials x 30 s "
                    "of the default method on every task, plus CBiRRT on two tasks (overrides --trials, "
                    "--timeout-s, --methods)")
    return ap


def _config(a, ap) -> tuple[BenchmarkConfig, object]:
    """The benchmark's configuration and its extra baseline trials, from the parsed arguments."""
    tasks = None if a.tasks == "all" else tuple(x.strip() for x in a.tasks.split(",") if x.strip())
    for t in tasks or ():
        try:
            resolve_task(t)
        except PipelineError as e:
            ap.error(f"--tasks: {e}")
    if a.quick:
        cfg, extra = replace(QUICK, tasks=tasks, seed0=a.seed0), QUICK_BASELINES
    else:
        if a.trials < 1:
            ap.error("--trials must be >= 1")
        if a.timeout_s <= 0:
            ap.error("--timeout-s must be positive")
        cfg = BenchmarkConfig(tasks=tasks, methods=_list(a.methods, METHODS, "methods", ap), trials=a.trials,
                              timeout_s=a.timeout_s, seed0=a.seed0)
        extra = None
    if a.workers is not None and a.workers < 1:
        ap.error("--workers must be >= 1")
    if a.learned is not None:
        cfg = replace(cfg, learned_dir=str(a.learned))
    robots = tuple(x.strip() for x in a.robots.split(",") if x.strip())
    if not robots:
        ap.error("--robots: give at least one robot")
    return replace(cfg, robots=robots, pose_scope=a.pose_constraint), extra


def main(argv: list[str] | None = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    cfg, extra = _config(a, ap)
    bar = None
    t0 = time.time()

    def progress(k, n, row):
        nonlocal bar
        if bar is None:
            bar = tqdm(total=n, unit="trial", dynamic_ncols=True, disable=None)
        bar.update(1)
        bar.set_postfix_str(f"{row.get('robot', '')} {row['task']} {row['method']} s{row['seed']}: {row['status']} "
                            f"{float(row['time_s']):.1f} s")

    try:
        df = run_benchmark(cfg, a.out, a.scheduler, a.workers, extra=extra, progress=progress, say=print)
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; rerun the same command to resume", file=sys.stderr)
        return 1
    finally:
        if bar is not None:
            bar.close()
    label = "Profile: --quick (5 trials x 30 s): a first look, not the paper's 50 x 180 s." if a.quick else ""
    files = write_reports(df, a.out, label)

    s = summary_frame(df)
    for r in s.itertuples():
        tm = "" if r.success == 0 else f", median {r.median_s:.2f} s"
        na = " (N/A)" if r.not_applicable == r.n else ""
        print(f"{r.robot:6s} {r.task:24s} {r.method:22s} {r.success}/{r.n}{tm}{na}")
    print(f"wrote {', '.join(Path(f).name for f in files.values())} in {a.out} ({time.time() - t0:.0f} s wall)")
    return 0

