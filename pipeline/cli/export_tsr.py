"""Write a run's (or a learn.py folder's) learned constraints as standard TSR files: the pose constraint
and the guiding TSRs, in the task's world frame on the robot's tool frame (the grasp folded in as
``Tw_e``), in the layout of the ``tsr`` library (PyPI ``sstsr``; ``tsr.TSRChain.from_yaml`` loads each
chain). Exit code 0 when written; 2 on bad input (one line naming the file), with nothing written."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tasks import resolve_task
from pipeline.core.errors import PipelineError
from pipeline.learning.learn import load_learned
from pipeline.outputs.tsr_export import ExportFormat, write_export

__all__ = ["main"]


def _task_name(folder: Path, learned_task: str) -> str:
    """The run's task (report.json names it: a transfer task plans with its paper task's constraints),
    else the task the constraints were learned for."""
    rep = folder / "report.json"
    if rep.is_file():
        try:
            d = json.loads(rep.read_text())
            return d.get("task_file") or d["task"]
        except (ValueError, KeyError, TypeError):
            pass
    return learned_task


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-export-tsr", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path, metavar="RUN_OR_LEARNED_DIR", help="a folder with learned.json")
    ap.add_argument("--format", choices=[f.value for f in ExportFormat], default=ExportFormat.SSTSR_YAML.value)
    ap.add_argument("--out", type=Path, required=True, metavar="FILE")
    ap.add_argument("--task", default=None, help="the task (a task file or a built-in name) whose frames place "
                    "the TSRs (default: the run's task, or the one the constraints were learned for)")
    a = ap.parse_args(argv)
    f = a.folder / "learned.json"
    if not f.is_file():
        print(f"error: {f}: no such file (give a run folder or a scripts/learn.py --out folder)", file=sys.stderr)
        return 2
    try:
        learned = load_learned(f)
    except (ValueError, KeyError, TypeError, IndexError) as e:
        print(f"error: {f}: not a learned.json ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})",
              file=sys.stderr)
        return 2
    name = a.task or _task_name(a.folder, learned.task)
    try:
        task = resolve_task(name)
    except PipelineError as e:
        print(f"error: {f}: {e}; pass --task", file=sys.stderr)
        return 2
    name = task.name
    out = write_export(a.out, task, learned, a.format)
    n = sum(g is not None for _, g in learned.guiding_ref)
    print(f"{name}: wrote {out} ({a.format}: the pose constraint and {n} guiding TSRs)")
    return 0
