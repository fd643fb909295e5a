"""Render a task's scene off-screen: the PR2 holding the object at the start, the goal, the demo path."""
from __future__ import annotations

import argparse
from pathlib import Path


import numpy as np

from tasks import TASK_NAMES
from tasks.show import save_task_picture


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='lfd-show', description=__doc__)
    ap.add_argument("task", choices=TASK_NAMES, metavar="TASK", help=f"one of: {', '.join(TASK_NAMES)}")
    ap.add_argument("--out", type=Path, default=None, help="PNG file to write (default: TASK.png)")
    ap.add_argument("--seed", type=int, default=0, help="seed for the IK of the shown configuration")
    ap.add_argument("--width", type=int, default=800, help="width of each of the two views (pixels)")
    a = ap.parse_args(argv)
    out = a.out or Path(f"{a.task}.png")
    save_task_picture(a.task, out, np.random.default_rng(a.seed), a.width, int(a.width * 0.75))
    print(f"wrote {out}")
    return 0

