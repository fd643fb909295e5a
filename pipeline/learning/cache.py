"""The stage cache: one way to obtain a task's learned constraints.

The key of a cached result hashes the demonstration file's bytes, the body names, the learning settings,
the seed, the package version, and the content of every project file learning can run (the mocap readers,
tasks and robots included, found by :func:`pipeline.core.sources.import_closure`) and of the robot data files.
Concurrent runs that need the same constraints learn them once: the first holds a lock on the key, the
others wait for it and reuse its result.
"""
from __future__ import annotations

import fcntl
import json
import logging
import threading
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from tasks import demo_path
from pipeline.learning.demonstration import Demonstration, load_demonstration
from pipeline.core.errors import InputError
from pipeline.learning.learn import LearnConfig, LearnedConstraints, learn, load_learned
from pipeline.core.diskcache import DiskCache, digest
from pipeline.core.sources import content_hash, import_closure

__all__ = ["VERSION", "LearnSettings", "Learned", "cache_dir", "code_hash", "cache_key", "cached_learn",
           "more_demonstrations",
           "learned_for_task"]

log = logging.getLogger(__name__)
VERSION = "0.1.0"

#: where learning starts: every project file these import (directly or not) is part of the cache key
_LEARNING_ENTRIES = ("pipeline.learning.learn", "pipeline.learning.demonstration", "tasks")
_ROOT = Path(__file__).resolve().parents[2]
#: ``ast.parse`` is not thread-safe in CPython 3.11 ("AST constructor recursion depth mismatch" when two
#: threads parse at once): the source walk runs under this lock
_HASH_LOCK = threading.Lock()


@dataclass(frozen=True)
class LearnSettings:
    """What a cached result depends on besides the files: the learning seed, the exploration processes
    (the result does not depend on them), the body names picked in the file, and ``fresh`` (learn again
    and overwrite the cached result)."""

    seed: int = 0
    n_workers: int = 2
    moving_body: str | None = None
    reference_body: str | None = None
    fresh: bool = False

    def learn_config(self) -> LearnConfig:
        cfg = LearnConfig()
        return replace(cfg, exploration=replace(cfg.exploration, n_workers=self.n_workers))


@dataclass(frozen=True)
class Learned:
    """Learned constraints, the file they are kept in, and how they were obtained (one line)."""

    constraints: LearnedConstraints
    file: Path
    how: str


_LEARNED = DiskCache("learned", "")  # a folder per key: learned.json and the lock of its learning


def cache_dir() -> Path:
    return _LEARNED.folder


def code_hash(root: Path | None = None) -> str:
    """The content of every source file learning can run (the mocap readers, tasks and robots included)
    and of the robot data files: a change to any of them invalidates the cached constraints."""
    root = _ROOT if root is None else Path(root)
    with _HASH_LOCK:
        files = import_closure(_LEARNING_ENTRIES, root) + sorted((root / "robots" / "data").glob("*"))
        return content_hash(files, root)


def cache_key(demo_file: Path, task, settings: LearnSettings, more_files=()) -> str:
    """The key of ``task``'s constraints learned from ``demo_file`` (and ``more_files``): the demos' bytes,
    the code, the task (its file, geometry and demonstration source: ``task.digest``) and the settings."""
    meta = json.dumps({"task": task.name, "task_digest": task.digest, "moving": settings.moving_body,
                       "reference": settings.reference_body, "seed": settings.seed,
                       "learn": asdict(settings.learn_config()), "version": VERSION}, sort_keys=True, default=str)
    more = [Path(f).read_bytes() for f in more_files]
    return digest(Path(demo_file).read_bytes(), *more, code_hash(), meta, length=20)


def cached_learn(learn_task, demo: Demonstration, demo_file: Path, settings: LearnSettings = LearnSettings(),
                 progress=None, more: tuple = ()) -> Learned:
    """The learned constraints of ``learn_task`` from ``demo`` (loaded from ``demo_file``) and the further
    ``(Demonstration, file)`` pairs ``more``: from the cache when the key matches (``settings.fresh``
    ignores it), else learned now and cached."""
    key = cache_key(demo_file, learn_task, settings, [f for _, f in more])
    cached = _LEARNED.path(key) / "learned.json"
    cached.parent.mkdir(parents=True, exist_ok=True)
    with open(cached.parent / ".lock", "a+b") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another run learning the same key finishes first
        if cached.exists() and not settings.fresh:
            return Learned(load_learned(cached), cached, f"reused the cached constraints ({cached.parent})")
        learned = learn(learn_task, demo, settings.learn_config(), np.random.default_rng(settings.seed),
                        progress=progress, more=tuple(d for d, _ in more))
        learned.save(cached)
    return Learned(learned, cached, f"learned in {learned.timings_s['total']:.1f} s")


def learned_for_task(task, learned_file: Path | None = None, settings: LearnSettings = LearnSettings(),
                     progress=None) -> Learned:
    """``learned_file`` (a ``learned.json``) when given, else the cached constraints of the task's own
    demonstration (learned now if not cached). A transfer variant uses its paper task's demonstration,
    learned in that task's scene."""
    if learned_file is not None:
        f = Path(learned_file)
        if f.is_dir():
            f = f / "learned.json"
        if not f.exists():
            raise InputError(f"{f}: no learned constraints there (scripts/learn.py {task.name} --out {f.parent})")
        return Learned(load_learned(f), f, f"loaded from {f}")
    learn_task = task.learn_task
    demo = load_demonstration(task)
    return cached_learn(learn_task, demo, demo_path(learn_task), settings, progress, more_demonstrations(task))


def more_demonstrations(task) -> tuple:
    """``(Demonstration, file)`` of each further demonstration of the task file (``[demo] more``)."""
    return tuple((load_demonstration(task, spec=s), s.path) for s in task.more_demos)
