"""The exploration's job scheduling (:mod:`pipeline.learning.exploration.workers`): this process and a helper
share the jobs, the helper is handed its next job as soon as it finishes one, and a helper that dies fails
the learning with a reason."""
import os
import time
from pathlib import Path
from dataclasses import replace

import pytest

import pipeline.learning.exploration.workers as workers_mod
from pipeline.core.errors import LearningError
from pipeline.learning.exploration import ExplorationConfig
from tasks import get_task

TWO = replace(ExplorationConfig(), n_workers=2, helper_min_work_s=0.0, fork_helper_min_work_s=0.0)


def _wait_here_for_the_helper(job):
    """A stand-in for a job (a module-level function: the pool pickles it by name; a spawned helper imports
    this module anew, so the job carries the pid of the process that runs the exploration). In the helper it
    leaves a mark and returns; in this process it waits until the helper has left ``need`` marks (or 120 s
    have passed), and says whether they came."""
    k, main_pid, marks, need = job
    if os.getpid() != main_pid:
        (Path(marks) / f"{k}").touch()
        return [(k, "helper", True)]
    deadline = time.monotonic() + 120.0
    while len(list(Path(marks).iterdir())) < need and time.monotonic() < deadline:
        time.sleep(0.01)
    return [(k, "main", len(list(Path(marks).iterdir())) >= need)]


def _the_helper_dies(job):
    k, main_pid = job
    if os.getpid() != main_pid:
        os._exit(3)
    time.sleep(0.05)
    return [(k, "main")]


def _no_scene(task, with_reach=False):
    """The helpers' initializer, without the scene these stand-in jobs do not use."""


def _run(monkeypatch, job_fn, n_jobs: int, extra: tuple = ()) -> list:
    """Run ``n_jobs`` jobs through the exploration's scheduler with ``job_fn`` in place of a pose
    exploration (each job ``(k, this pid, *extra)``); returns what reached the caller, in order of arrival."""
    monkeypatch.setattr(workers_mod, "_worker_run", job_fn)
    monkeypatch.setattr(workers_mod, "_worker_init", _no_scene)
    got = []
    jobs = [(k, os.getpid(), *extra) for k in range(n_jobs)]
    with workers_mod.ExplorationWorkers(get_task("remove_nut"), TWO) as workers:
        workers_mod.run_jobs(workers, jobs, got.extend)
    return got


def test_a_helper_gets_its_next_job_while_this_process_is_still_busy(monkeypatch, tmp_path):
    """This process's first job does not end until the helper has finished 5 jobs: handed out only between
    this process's own jobs, the helper would have had at most one. No clock decides it."""
    got = _run(monkeypatch, _wait_here_for_the_helper, 12, (str(tmp_path), 5))
    assert sorted(k for k, _, _ in got) == list(range(12))  # every job once
    mine = [ok for _, who, ok in got if who == "main"]
    assert mine and all(mine), got
    assert sum(who == "helper" for _, who, _ in got) >= 5


def test_a_helper_that_dies_fails_the_exploration_with_a_reason(monkeypatch):
    with pytest.raises(LearningError, match="an exploration worker died"):
        _run(monkeypatch, _the_helper_dies, 12)
