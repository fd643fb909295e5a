"""The exploration's job scheduling: this process and a helper share the jobs, the helper is handed its next
job as soon as it finishes one, and a helper that dies fails the learning with a reason."""
import os
import time
from dataclasses import replace

import pytest

import pipeline.exploration as exploration
from pipeline.errors import LearningError
from pipeline.exploration import ExplorationConfig
from tasks import get_task

TWO = replace(ExplorationConfig(), n_workers=2, helper_min_work_s=0.0, fork_helper_min_work_s=0.0)


def _slow_here_fast_in_the_helper(job):
    """A stand-in for a job (a module-level function: the pool pickles it by name; a spawned helper imports
    this module anew, so the job carries the pid of the process that runs the exploration)."""
    k, main_pid = job
    in_main = os.getpid() == main_pid
    time.sleep(0.5 if in_main else 0.01)
    return [(k, "main" if in_main else "helper")]


def _the_helper_dies(job):
    k, main_pid = job
    if os.getpid() != main_pid:
        os._exit(3)
    time.sleep(0.05)
    return [(k, "main")]


def _no_scene(task, with_reach=False):
    """The helpers' initializer, without the scene these stand-in jobs do not use."""


def _run(monkeypatch, job_fn, n_jobs: int) -> list:
    """Run ``n_jobs`` jobs through the exploration's scheduler with ``job_fn`` in place of a pose
    exploration; returns what reached the caller, in order of arrival."""
    monkeypatch.setattr(exploration, "_worker_run", job_fn)
    monkeypatch.setattr(exploration, "_worker_init", _no_scene)
    got = []
    jobs = [(k, os.getpid()) for k in range(n_jobs)]
    with exploration.ExplorationWorkers(get_task("remove_nut"), TWO) as workers:
        exploration._run_jobs(workers, jobs, got.extend)
    return got


def test_a_helper_gets_its_next_job_while_this_process_is_still_busy(monkeypatch):
    got = _run(monkeypatch, _slow_here_fast_in_the_helper, 40)
    assert sorted(k for k, _ in got) == list(range(40))  # every job once
    by_helper = sum(who == "helper" for _, who in got)
    # handed out only between this process's own jobs, the helper would run at most one job per job of this
    # process (at most 21 of 40); a spawned helper takes ~1-2.5 s to start (this process does 2-5 jobs)
    assert by_helper >= 28, got


def test_a_helper_that_dies_fails_the_exploration_with_a_reason(monkeypatch):
    with pytest.raises(LearningError, match="an exploration worker died"):
        _run(monkeypatch, _the_helper_dies, 12)
