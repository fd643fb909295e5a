"""The built-in tasks: the five paper tasks and the three transfer variants of Section 5.3 (Li & Berenson,
ISRR 2016), each a task file ``tasks/<name>/task.toml`` read by :func:`tasks.task_file.load_task_file`, the
same reader as a user's task file.

World: PR2 base_footprint at the origin facing +x, z up. The hub's axle points at the robot (hub z = -x
world, hub y = up); the shelf's x points away from the robot.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from pipeline.core.errors import InputError
from tasks.task import Task
from tasks.task_file import load_task_file

__all__ = ["TASK_NAMES", "PAPER_TASKS", "TRANSFER_TASKS", "BUILTIN_DIR", "get_task", "resolve_task", "task_file_of"]

BUILTIN_DIR = Path(__file__).resolve().parent
PAPER_TASKS = ("unhang_tire", "hang_tire", "remove_nut", "insert_nut", "retrieve_cup")
TRANSFER_TASKS = ("remove_nut_obstacle", "insert_nut_lower_right", "retrieve_cup_obstacle")
TASK_NAMES = PAPER_TASKS + TRANSFER_TASKS


def task_file_of(name: str) -> Path:
    """``tasks/<name>/task.toml`` of a built-in task."""
    if name not in TASK_NAMES:
        raise KeyError(f"unknown task {name!r}; tasks: {', '.join(TASK_NAMES)}")
    return BUILTIN_DIR / name / "task.toml"


@lru_cache(maxsize=None)
def get_task(name: str) -> Task:
    """The built-in task by name (see ``TASK_NAMES``)."""
    return load_task_file(task_file_of(name))


@lru_cache(maxsize=32)
def _load_cached(path: Path, mtime_ns: int) -> Task:
    return load_task_file(path)


def resolve_task(spec: str | Path) -> Task:
    """A built-in task's name or the path of a task file (a directory holding ``task.toml`` also works)."""
    s = str(spec)
    if s in TASK_NAMES:
        return get_task(s)
    p = Path(s).expanduser()
    if p.is_dir():
        p = p / "task.toml"
    if p.suffix == ".toml" or p.exists() or "/" in s:
        if not p.is_file():
            raise InputError(f"{p}: no such task file")
        p = p.resolve()
        return _load_cached(p, p.stat().st_mtime_ns)
    raise InputError(f"unknown task {s!r}: give a task file (path/to/task.toml) or one of {', '.join(TASK_NAMES)}")
