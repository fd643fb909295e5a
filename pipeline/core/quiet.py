"""Silence C-level prints: PyBullet's build banner on import (:mod:`pipeline.core.bullet`), and the PR2 URDF's
many "No inertial data" warnings. Imports nothing from the project, so every layer can use it."""
from __future__ import annotations

import ctypes
import os
import sys
from contextlib import contextmanager

try:
    _LIBC = ctypes.CDLL(None)
except OSError:  # not a POSIX C library: C-level buffers cannot be flushed
    _LIBC = None


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (stdout to a pipe is fully buffered: without this, what was
    printed while silenced would reach the real stdout when the process exits)."""
    if _LIBC is not None:
        _LIBC.fflush(None)

__all__ = ["fd_silenced", "c_stdout_silenced"]


@contextmanager
def fd_silenced(fd: int):
    """Redirect file descriptor ``fd`` (1 stdout, 2 stderr) to /dev/null for the duration; Python's and
    the C library's buffers are flushed first and after."""
    stream = {1: sys.stdout, 2: sys.stderr}.get(fd)
    try:
        if stream is not None:
            stream.flush()
        saved = os.dup(fd)
    except (OSError, ValueError, AttributeError):  # no real stream (embedded, closed): nothing to silence
        yield
        return
    _flush_c_stdio()
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


def c_stdout_silenced():
    """Redirect file descriptor 1 to /dev/null for the duration (Python-level output is flushed first)."""
    return fd_silenced(1)
