"""The benchmark's machinery: a tiny configuration on a LocalCluster, the
resume logic after a kill, and a real `dask scheduler` + `dask worker` on 127.0.0.1 through --scheduler."""
import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pipeline.benchmarks.paper import read_trials

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = [sys.executable, str(ROOT / "scripts" / "benchmark.py")]


@pytest.fixture(scope="module")
def tiny(learned_dir):
    """A tiny benchmark's arguments: the cup, 30 s, constraints learned for this test session."""
    return ["--tasks", "retrieve_cup", "--timeout-s", "30", "--learned", str(learned_dir("retrieve_cup"))]


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _keys(df):
    return [(r.task, r.method, int(r.seed)) for r in df.itertuples()]


def test_tiny_benchmark_on_a_local_cluster(tmp_path, tiny):
    from pipeline.benchmarks.paper import BenchmarkConfig, run_benchmark
    from pipeline.benchmarks.report import write_reports

    cfg = BenchmarkConfig(tasks=("retrieve_cup",), methods=("cbirrt-guiding-pose", "cbirrt"), trials=2,
                          timeout_s=30.0, learned_dir=tiny[-1])
    seen = []
    df = run_benchmark(cfg, tmp_path, workers=2, progress=lambda k, n, row: seen.append((k, n)))
    assert sorted(_keys(df)) == sorted([("retrieve_cup", m, s) for m in cfg.methods for s in (0, 1)])
    assert seen[-1] == (4, 4)
    st = dict(zip(zip(df["method"], df["seed"]), df["status"]))
    # CBiRRT keeps no pose constraint: not applicable to the cup, as in the paper; the method solves it
    assert st[("cbirrt", 0)] == st[("cbirrt", 1)] == "not_applicable"
    assert st[("cbirrt-guiding-pose", 0)] == "success"
    assert set(df["commit"]) and df["worker"].str.startswith("tcp://").all()
    on_disk = read_trials(tmp_path)
    assert len(on_disk) == 4
    files = write_reports(df, tmp_path)
    t1 = Path(files["table1"]).read_text()
    assert "| retrieve_cup | N/A | N/A |" in t1 and "/2 (30 s)" in t1
    assert Path(files["times"]).stat().st_size > 5000


def test_resume_after_a_kill_loses_nothing_and_duplicates_nothing(tmp_path, tiny):
    args = SCRIPT + tiny + ["--methods", "cbirrt-guiding-pose", "--trials", "3", "--workers", "1", "--out", str(tmp_path)]
    p = subprocess.Popen(args, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    t0 = time.time()
    try:
        while time.time() - t0 < 240:
            if len(read_trials(tmp_path)) >= 1:
                break
            if p.poll() is not None:
                break
            time.sleep(0.2)
    finally:
        os.killpg(p.pid, signal.SIGKILL)  # the script, its LocalCluster and its workers
        p.wait()
    first = read_trials(tmp_path)
    assert 1 <= len(first) < 3, "the kill should land between trials"
    r = subprocess.run(args, env=_env(), capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert f"{len(first)} trials already in" in r.stdout
    df = read_trials(tmp_path)
    assert sorted(_keys(df)) == [("retrieve_cup", "cbirrt-guiding-pose", s) for s in range(3)]
    kept = df.merge(first[["task", "method", "seed", "wall_s"]], on=["task", "method", "seed"], suffixes=("", "_before"))
    assert len(kept) == len(first) and (kept["wall_s"] == kept["wall_s_before"]).all()  # not rerun
    assert (tmp_path / "table1.md").exists() and (tmp_path / "times.png").exists()


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def dask_cluster(n_workers: int):
    """A ``dask scheduler`` and a ``dask worker --nworkers N`` on 127.0.0.1, started as a user starts them;
    yields (address, env, the worker command's process), and stops them all at the end."""
    dask = str(Path(sys.executable).parent / "dask")
    if not Path(dask).exists():
        pytest.fail(f"{dask}: the dask command-line tool (package distributed) is not installed")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = _env()
    env["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] = "False"
    quiet = dict(env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              **quiet)]
    try:
        time.sleep(2.0)
        procs.append(subprocess.Popen([dask, "worker", addr, "--nthreads", "1", "--nworkers", str(n_workers),
                                       "--no-dashboard"], **quiet))
        from distributed import Client

        with Client(addr, timeout="30s") as c:
            c.wait_for_workers(n_workers, timeout=60)
        yield addr, env, procs[1]
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)


def test_runs_through_a_running_scheduler(tmp_path, tiny):
    with dask_cluster(1) as (addr, env, _):
        args = SCRIPT + tiny + ["--methods", "cbirrt-guiding-pose,cbirrt", "--trials", "1", "--scheduler", addr,
                                "--out", str(tmp_path)]
        r = subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr[-2000:]
        assert f"at {addr}" in r.stdout
        df = read_trials(tmp_path)
        assert sorted(df["method"]) == ["cbirrt", "cbirrt-guiding-pose"]
        assert df["worker"].str.startswith("tcp://127.0.0.1").all()


def test_bad_arguments_exit_2_with_one_line(tmp_path, capsys, tiny):
    from pipeline.benchmarks.cli.benchmark import main

    with pytest.raises(SystemExit) as e:
        main(["--tasks", "no_such_task", "--out", str(tmp_path)])
    assert e.value.code == 2 and "unknown task 'no_such_task'" in capsys.readouterr().err
    (tmp_path / "trials.parquet").write_text("not parquet")
    assert main(tiny + ["--trials", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "cannot be read" in err and [ln for ln in err.splitlines() if ln.startswith("error:")] == [err.strip()]
    assert (tmp_path / "trials.parquet").read_text() == "not parquet"  # never overwritten


def test_a_worker_killed_in_a_trial_loses_nothing_and_duplicates_nothing(tmp_path, tiny):
    """A dask worker process killed (SIGKILL) in the middle of its trial: its nanny starts a new one, the
    scheduler runs the trial again, and the rows come out complete and unique."""
    import psutil

    with dask_cluster(2) as (addr, env, worker_cmd):
        args = SCRIPT + tiny + ["--methods", "cbirrt-guiding-pose", "--trials", "6", "--scheduler", addr,
                                "--out", str(tmp_path)]
        bench = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t0 = time.time()
        killed = None
        while time.time() - t0 < 240 and killed is None and bench.poll() is None:
            if len(read_trials(tmp_path)) >= 1:  # trials are running on both workers now
                # the worker processes: the nannies' spawned children (not their resource trackers)
                workers = [c for c in psutil.Process(worker_cmd.pid).children(recursive=True)
                           if "spawn_main" in " ".join(c.cmdline())]
                if workers:
                    killed = workers[0].pid
                    os.kill(killed, signal.SIGKILL)
            time.sleep(0.1)
        out, err = bench.communicate(timeout=600)
        assert killed is not None, "the benchmark ended before a worker could be killed"
        assert bench.returncode == 0, err[-2000:]
        df = read_trials(tmp_path)
        assert sorted(_keys(df)) == [("retrieve_cup", "cbirrt-guiding-pose", s) for s in range(6)]
        assert (df["status"] == "success").all()


def test_the_benchmark_takes_a_task_file(tmp_path):
    """A user's task file in --tasks: its rows carry the task's name, its constraints learned for it."""
    from pipeline.benchmarks.cli.benchmark import main
    peg = Path(__file__).resolve().parents[3] / "tasks" / "examples" / "peg_in_hole" / "task.toml"
    code = main(["--tasks", str(peg), "--methods", "cbirrt-guiding-pose", "--trials", "2", "--timeout-s", "30",
                 "--workers", "1", "--out", str(tmp_path)])
    assert code == 0
    df = read_trials(tmp_path)
    assert sorted(df["task"]) == ["peg_in_hole", "peg_in_hole"] and (df["status"] == "success").all()
