"""How helper processes start (:mod:`pipeline.core.processes`): fork only from a process with one thread."""
import multiprocessing as mp
import threading

import pytest

import pipeline.core.processes as processes
from pipeline.core.processes import helper_context

needs_fork = pytest.mark.skipif("fork" not in mp.get_all_start_methods(), reason="no fork on this platform")


@needs_fork
def test_a_process_with_one_thread_forks_its_helpers(monkeypatch):
    monkeypatch.setattr(processes.threading, "active_count", lambda: 1)
    assert helper_context().get_start_method() == "fork"


@needs_fork
def test_a_process_with_another_thread_spawns_its_helpers(monkeypatch):
    """A fork beside a running thread can inherit a lock that thread holds: then the helpers spawn."""
    monkeypatch.setattr(processes.threading, "active_count", lambda: 2)
    assert helper_context().get_start_method() == "spawn"


def test_a_real_second_thread_makes_the_helpers_spawn():
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert helper_context().get_start_method() == "spawn"
    finally:
        stop.set()
        t.join()


def test_without_fork_the_helpers_spawn(monkeypatch):
    monkeypatch.setattr(processes.mp, "get_all_start_methods", lambda: ["spawn"])
    assert helper_context().get_start_method() == "spawn"
