import multiprocessing as mp
import threading

import pytest

from pipeline.processes import helper_context


def test_helpers_fork_only_from_a_process_with_one_thread():
    """A fork beside a running thread can inherit a lock that thread holds: then the helpers spawn."""
    if "fork" not in mp.get_all_start_methods():
        pytest.skip("no fork on this platform")
    stop = threading.Event()
    if threading.active_count() == 1:
        assert helper_context().get_start_method() == "fork"
    t = threading.Thread(target=stop.wait)
    t.start()
    try:
        assert helper_context().get_start_method() == "spawn"
    finally:
        stop.set()
        t.join()
