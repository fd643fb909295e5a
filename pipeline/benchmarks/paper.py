"""The paper's benchmark (Tables 1-2, Section 5.3) on Dask: every (task, method, seed) trial is one Dask task.

Workers keep one PyBullet client and the loaded scene per task between trials
(:func:`pipeline.benchmarks.planning.trial_row`); the learned constraints are computed (or taken from the stage
cache) once per paper task on the client and shipped to the workers with the trials. Rows are written to
``DIR/trials.parquet`` as trials finish (atomically: a rewrite of the whole file, a few ms for thousands of
rows), and a rerun with the same DIR skips the finished (task, method, seed) trials, so a crash or Ctrl-C
loses at most the trials in flight.

Without a scheduler address a ``LocalCluster`` with one single-threaded worker process per core is started
and shut down here; with ``scheduler="tcp://HOST:PORT"`` the trials go to that cluster, whose workers must
have this package installed.
"""
from __future__ import annotations

import io
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path

import dask
import pandas as pd
from distributed import Client, LocalCluster, as_completed, get_worker

from mocap_io.atomic import atomic_write_bytes
from tasks import TASK_NAMES, resolve_task
from pipeline.learning.cache import VERSION, LearnSettings, learned_for_task
from pipeline.core.errors import PipelineError
from pipeline.core.sources import git_commit
from pipeline.planning.api import METHODS
from pipeline.benchmarks.planning import trial_row
from pipeline.benchmarks.report import COLUMNS

__all__ = ["BenchmarkConfig", "QUICK", "run_benchmark", "read_trials", "trial_plan", "TRIALS_FILE", "DEFAULT_ROBOT"]

log = logging.getLogger(__name__)
TRIALS_FILE = "trials.parquet"


@dataclass(frozen=True)
class BenchmarkConfig:
    """What to run. ``tasks``/``methods`` None = all eight tasks / the paper's four planners and OMPL."""

    tasks: tuple | None = None
    methods: tuple | None = None
    robots: tuple | None = None  # None: the PR2, the paper's robot
    trials: int = 50  # seeds seed0 .. seed0 + trials - 1 per task and method (the paper: 50)
    timeout_s: float = 180.0  # per trial (the paper: 3 min for its method; 30 min for the baselines)
    seed0: int = 0
    learn_seed: int = 0  # the seed of the one learning run per paper task
    learned_dir: str | None = None  # DIR/<paper task>/learned.json instead of learning (or the cache)
    pose_scope: str | None = None  # where the pose constraint holds (--pose-constraint); None: each task file's


#: ``--quick``: a first look in about 10 minutes on 2 cores (5 x 30 s of the default method per task, and one
#: baseline on two tasks, whose failures take the whole timeout)
QUICK = BenchmarkConfig(methods=("cbirrt-guiding-pose",), trials=5, timeout_s=30.0)
QUICK_BASELINES = {"cbirrt": ("unhang_tire", "retrieve_cup")}


def all_methods() -> tuple:
    """The paper's four planners and OMPL's RRTConnect: the tables' columns."""
    return tuple(m for m, _ in COLUMNS)


DEFAULT_ROBOT = "pr2"


def trial_plan(cfg: BenchmarkConfig, extra: dict | None = None) -> list[tuple[str, str, int, str]]:
    """The (task, method, seed, robot) trials of a configuration, in submission order (seed-major, so that
    an interrupted run has covered every task, method and robot about equally). ``extra``: method -> tasks
    added."""
    tasks = list(cfg.tasks or TASK_NAMES)
    methods = list(cfg.methods or all_methods())
    robots = list(cfg.robots or (DEFAULT_ROBOT,))
    out = []
    for s in range(cfg.seed0, cfg.seed0 + cfg.trials):
        for r in robots:
            for t in tasks:
                for m in methods:
                    out.append((t, m, s, r))
            for m, ts in (extra or {}).items():
                for t in ts:
                    if m not in methods and t in tasks:
                        out.append((t, m, s, r))
    return out


def read_trials(out_dir: Path) -> pd.DataFrame:
    """The trials table in ``out_dir`` (empty if there is none yet). Safe while a benchmark is writing it:
    the file is read in one piece first, since pyarrow's dataset reader takes the size from one ``stat``
    and the bytes from a later ``open``, which straddle an atomic replace."""
    f = Path(out_dir) / TRIALS_FILE
    try:
        data = f.read_bytes()
    except FileNotFoundError:
        return pd.DataFrame()
    try:
        df = pd.read_parquet(io.BytesIO(data))
        if len(df) and "robot" not in df:  # rows from before robots were a column: the PR2's
            df["robot"] = DEFAULT_ROBOT
        elif len(df):
            df["robot"] = df["robot"].fillna(DEFAULT_ROBOT)
        return df
    except Exception as e:  # a foreign or damaged file: never overwrite it silently
        raise PipelineError(f"{f}: cannot be read as the benchmark's trials table ({e}); move it away or pick "
                            "another --out") from e


def _write_trials(out_dir: Path, rows: list[dict]) -> None:
    buf = io.BytesIO()
    pd.DataFrame(rows).to_parquet(buf, index=False)
    atomic_write_bytes(Path(out_dir) / TRIALS_FILE, buf.getvalue())


def learned_for_tasks(tasks, cfg: BenchmarkConfig, say=lambda s: None) -> dict:
    """Paper task name -> LearnedConstraints, one per paper task (transfer tasks use their paper task's):
    ``cfg.learned_dir/<paper task>/learned.json``, or the stage cache."""
    out = {}
    for t in tasks:
        task = resolve_task(t)
        paper = task.learn_task.name
        if paper in out:
            continue
        f = None if not cfg.learned_dir else Path(cfg.learned_dir) / paper / "learned.json"
        got = learned_for_task(task.learn_task, f, LearnSettings(seed=cfg.learn_seed))
        out[paper] = got.constraints
        say(f"{paper}: {got.how}")
    return out


def cpu_times() -> tuple[int, int] | None:
    """(steal, total) CPU jiffies of the machine from /proc/stat (Linux), or None. On a virtual machine
    the steal share is the CPU time the host gave to others: timings inflate by about 1 / (1 - share)."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
        return (v[7] if len(v) > 7 else 0), sum(v[:8])
    except (OSError, ValueError, IndexError):
        return None


def steal_share(a, b) -> float | None:
    if a is None or b is None or b[1] <= a[1]:
        return None
    return round((b[0] - a[0]) / (b[1] - a[1]), 3)


def _worker_trial(task_name: str, method: str, seed: int, timeout_s: float, learned, meta: dict,
                  robot: str = DEFAULT_ROBOT, pose_scope: str | None = None) -> dict:
    """Runs on a Dask worker: one trial, with the worker's address, the machine's CPU steal share during the
    trial and the run's metadata."""
    t0 = time.perf_counter()
    c0 = cpu_times()
    try:
        row = trial_row(task_name, method, seed, timeout_s, learned, robot, pose_scope)
    except Exception as e:  # a bug or a bad scene must not take the whole benchmark down: it is a row
        row = {"task": task_name, "method": method, "seed": seed, "robot": robot, "status": "error",
               "reason": f"{type(e).__name__}: {e}", "time_s": round(time.perf_counter() - t0, 3)}
    try:
        row["worker"] = get_worker().address
    except ValueError:
        row["worker"] = f"pid {os.getpid()}"
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    row["cpu_steal"] = steal_share(c0, cpu_times())
    row["timeout_s"] = float(timeout_s)
    row.update(meta)
    return row


#: worker settings: Dask's statistical profiler samples the worker threads' stacks every 10 ms, which
#: slowed these pure-Python trials by about 1.5x (measured against a multiprocessing pool in one run); the
#: event loop's health tick (every 20 ms) and the memory and system monitors (100 and 500 ms) wake the
#: worker's event loop beside the trial's thread: at 1 s, 1 s and 5 s insert_nut's median over 30 seeds in
#: one worker went from 0.279 to 0.257 s (0.226 s in a plain process, the same paths)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.worker.profile.interval": "10s",
                 "distributed.worker.profile.cycle": "100s", "distributed.admin.tick.interval": "1s",
                 "distributed.admin.tick.limit": "30s", "distributed.worker.memory.monitor-interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s"}


def _cluster(scheduler: str | None, workers: int | None):
    dask.config.set(WORKER_CONFIG)

    if scheduler:
        try:
            return Client(scheduler, timeout="20s"), None
        except OSError as e:
            raise PipelineError(f"--scheduler {scheduler}: cannot connect ({e}); start one with `dask scheduler` "
                                "and `dask worker ADDRESS --nthreads 1`") from e
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    return Client(cluster), cluster


def _checked_names(cfg: BenchmarkConfig) -> dict:
    """{task spec: task name} of the benchmark's tasks, each checked with its robots, the methods and the
    trial counts (a PipelineError naming the option otherwise)."""
    names = {}
    for t in cfg.tasks or TASK_NAMES:
        try:
            task = resolve_task(t)
        except PipelineError as e:
            raise PipelineError(f"--tasks: {e}") from e
        names[t] = task.name
        for r in cfg.robots or ():
            try:
                task.for_robot(r)
            except PipelineError as e:
                raise PipelineError(f"--robots: {e}") from e
    for m in cfg.methods or ():
        if m not in METHODS:
            raise PipelineError(f"--methods: unknown method {m!r} (known: {', '.join(METHODS)})")
    if cfg.trials < 1 or cfg.timeout_s <= 0:
        raise PipelineError(f"--trials must be >= 1 and --timeout-s > 0 (got {cfg.trials}, {cfg.timeout_s})")
    return names


def _refuse_other_scope(rows: list, want: set, out_dir: Path) -> None:
    """Trials of another pose-constraint scope in ``out_dir`` are not resumed as if they were of ``want``."""
    scopes = {r["pose_scope"] for r in rows if isinstance(r.get("pose_scope"), str)}
    if scopes - want:
        raise PipelineError(f"{out_dir / TRIALS_FILE}: its trials ran with --pose-constraint "
                            f"{', '.join(sorted(scopes))}; give another --out for {', '.join(sorted(want))}")


def run_benchmark(cfg: BenchmarkConfig, out_dir: Path, scheduler: str | None = None, workers: int | None = None,
                  extra: dict | None = None, progress=None, say=lambda s: None) -> pd.DataFrame:
    """Run the trials of ``cfg`` that ``out_dir/trials.parquet`` does not have yet; returns all rows.
    ``progress(done, total, row)`` after each finished trial."""
    names = _checked_names(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    old = read_trials(out_dir)
    rows = old.to_dict("records") if len(old) else []
    _refuse_other_scope(rows, {resolve_task(t).pose_scope if cfg.pose_scope is None else cfg.pose_scope
                               for t in names}, out_dir)
    done = {(r["task"], r["method"], int(r["seed"]), r["robot"]) for r in rows}
    todo = [k for k in trial_plan(cfg, extra) if (names.get(k[0], k[0]), k[1], k[2], k[3]) not in done]
    say(f"{len(done)} trials already in {out_dir / TRIALS_FILE}; {len(todo)} to run")
    if not todo:
        return pd.DataFrame(rows)
    learned = learned_for_tasks(sorted({k[0] for k in todo}), cfg, say)
    meta = {"version": VERSION, "commit": git_commit()}
    client, cluster = _cluster(scheduler, workers)
    try:
        say(f"dask: {len(client.scheduler_info()['workers'])} workers at {client.scheduler.address}")
        shipped = {}
        for paper, lc in learned.items():
            shipped[paper] = client.scatter(lc, broadcast=True)
        futures = []
        for t, m, s, r in todo:
            paper = resolve_task(t).learn_task.name
            futures.append(client.submit(_worker_trial, t, m, s, cfg.timeout_s, shipped[paper], meta, r, cfg.pose_scope,
                                         pure=False,
                                         key=f"trial-{r}-{t}-{m}-{s}-{time.time_ns()}"))
        try:
            for k, fut in enumerate(as_completed(futures), 1):
                row = fut.result()
                rows.append(row)
                _write_trials(out_dir, rows)
                if progress:
                    progress(k, len(todo), row)
        except KeyboardInterrupt:
            say(f"interrupted: {len(rows) - len(done)} new trials kept in {out_dir / TRIALS_FILE}; rerun to resume")
            for f in futures:
                f.cancel()
            raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return pd.DataFrame(rows)
