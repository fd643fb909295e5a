"""How helper processes start.

A forked helper inherits this process's imports and starts in ~0.1 s; a spawned one imports the pipeline
again (~1-2.5 s: numpy, scipy, PyBullet, Pinocchio, toppra). Forking is safe only from a process that runs
no other thread (a fork beside a running thread can inherit a lock that thread holds), and only where the
platform has it (not on Windows or, by default, macOS). Either way a helper builds its own PyBullet client.
"""
from __future__ import annotations

import multiprocessing as mp
import threading

__all__ = ["helper_context"]


def helper_context():
    """``fork`` where the platform has it and this process runs one thread, else ``spawn``."""
    if "fork" in mp.get_all_start_methods() and threading.active_count() == 1:
        return mp.get_context("fork")
    return mp.get_context("spawn")
