"""Render a task's scene off-screen: the robot holding the object at the start, the goal, the demonstrated
path on the geometry (a wrong rigid-body pivot shows at once: the path runs beside the passage)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from tasks import TASK_NAMES, demo_truth_path, resolve_task, with_demo_endpoints
from tasks.show import save_task_picture
from pipeline.learning.demonstration import load_demonstration
from pipeline.core.errors import PipelineError
from pipeline.learning.learn import examine_demonstration, misplaced_message

__all__ = ["main", "picture"]


def picture(task_spec, out: Path | None, seed: int = 0, width: int = 800, say=print, robot: str | None = None) -> Path:
    """Load a task and its demonstration, write the task's picture (to ``out``, default ``<name>.png``) and
    say how the demonstration sits in the geometry. Raises a ``PipelineError`` for bad input."""
    task = resolve_task(task_spec).for_robot_ref(robot)
    demo = load_demonstration(task)
    task = with_demo_endpoints(task, demo.T_ref_obj, demo.T_tool_object)
    est, contact = examine_demonstration(task.learn_task, demo.T_ref_obj)
    out = out or Path(f"{task.name}.png")
    own_path = None if demo_truth_path(task).exists() else demo.T_ref_obj
    save_task_picture(task, out, np.random.default_rng(seed), width, int(width * 0.75), T_ref_path=own_path,
                      mouth_index=est.at_index, clearance_m=est.clearance_m)
    say(f"wrote {out}")
    if contact.misplaced:
        print(f"warning: {misplaced_message(task, contact)}", file=sys.stderr)
    else:
        say(f"{100 * contact.colliding_share:.0f} % of the demonstrated poses graze the geometry, at most "
            f"{contact.max_penetration_m * 1000:.2f} mm deep; tightest clearance {est.clearance_m * 1000:.2f} mm")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='lfd-show', description=__doc__)
    ap.add_argument("task", metavar="TASK", help=f"a task file or a built-in task: {', '.join(TASK_NAMES)}")
    ap.add_argument("--out", type=Path, default=None, help="PNG file to write (default: TASK.png)")
    ap.add_argument("--seed", type=int, default=0, help="seed for the IK of the shown configuration")
    ap.add_argument("--width", type=int, default=800, help="width of each of the two views (pixels)")
    ap.add_argument("--robot", default=None, help="a built-in robot's name or a robot file (default: the task "
                    "file's [robot])")
    a = ap.parse_args(argv)
    try:
        picture(a.task, a.out, a.seed, a.width, robot=a.robot)
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0
