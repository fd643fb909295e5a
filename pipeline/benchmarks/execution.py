"""The end-to-end benchmark's layout: one run folder per (task, seed, retimer)."""
from __future__ import annotations

from pathlib import Path

__all__ = ["bench_run_dir"]


def bench_run_dir(runs: Path, task_name: str, seed: int, retimer: str) -> Path:
    """The folder of one end-to-end benchmark run (``scripts/bench_execution.py``) under ``runs``."""
    return Path(runs) / f"{task_name}-s{seed}-{retimer}"
