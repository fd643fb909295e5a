#!/usr/bin/env python3
"""One demonstration in, the PR2 doing the task out: import -> filter -> align -> learn -> plan -> retime
-> execute (PyBullet physics) -> video, everything in one folder (default runs/TASK-<timestamp>/):
report.json, learned.json, ratio.png, tsr.png, path.npz, trajectory.csv, execution.mp4, keyframes.png.

Exit code 0 only when the execution succeeds; 1 when a stage fails (one line says which and why; what was
produced so far stays in the folder); 2 on bad input."""
import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    from pipeline.planning.api import DEFAULT_METHOD, METHODS
    from tasks import TASK_NAMES, get_task

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", nargs="?", metavar="TASK", help=f"one of: {', '.join(TASK_NAMES)}")
    ap.add_argument("--list", action="store_true", help="list the tasks and exit")
    ap.add_argument("--out", type=Path, default=None, metavar="DIR")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD)
    ap.add_argument("--retimer", choices=("toppra", "ruckig"), default="toppra")
    ap.add_argument("--no-video", action="store_true", help="skip the video and keyframes (faster)")
    ap.add_argument("--timeout-s", type=float, default=180.0, help="planning time limit (default 180 s)")
    ap.add_argument("--demo", type=Path, default=None, metavar="FILE.csv", help="your own mocap export of the task")
    ap.add_argument("--moving-body", default=None, help="rigid body name of the moving object in --demo")
    ap.add_argument("--reference-body", default=None, help="rigid body name of the reference object in --demo")
    ap.add_argument("--fresh", action="store_true", help="ignore the cached learned constraints")
    a = ap.parse_args()
    if a.list:
        for n in TASK_NAMES:
            t = get_task(n)
            kind = f"transfer of {t.transfer_of}" if t.transfer_of else "paper task"
            print(f"{n:24s} {kind:26s} {t.description}")
        return 0
    if a.task is None:
        ap.error("TASK is required (or --list)")
    if a.task not in TASK_NAMES:
        print(f"error: unknown task {a.task!r}; tasks: {', '.join(TASK_NAMES)}", file=sys.stderr)
        return 2
    if a.demo is not None and not a.demo.exists():
        print(f"error: {a.demo}: no such file", file=sys.stderr)
        return 2
    if a.timeout_s <= 0:
        ap.error("--timeout-s must be positive")

    from mocap_io import MocapFormatError
    from pipeline.errors import DemonstrationError
    from pipeline.run import RunConfig, StageError, run_task

    out = a.out or Path("runs") / f"{a.task}-{time.strftime('%Y%m%d-%H%M%S')}"
    cfg = RunConfig(seed=a.seed, method=a.method, retimer=a.retimer, video=not a.no_video,
                    planning_timeout_s=a.timeout_s, fresh=a.fresh, demo=None if a.demo is None else str(a.demo),
                    moving_body=a.moving_body, reference_body=a.reference_body)
    state = {"stage": None}

    def bar(stage, done, total):
        if state["stage"] != stage:
            state["stage"] = stage
        n = int(30 * done / max(total, 1))
        print(f"\r      {stage} [{'#' * n}{'.' * (30 - n)}] {done}/{total}", end="" if done < total else "\n", flush=True)

    def say(line):
        if state["stage"] is not None:
            print()
            state["stage"] = None
        if line:
            print(line, flush=True)

    t0 = time.time()
    print(f"{a.task}: writing into {out}/", flush=True)
    try:
        rep = run_task(a.task, out, cfg, say=say, bar=bar)
    except (MocapFormatError, DemonstrationError) as e:
        say("")
        print(f"error: {e}", file=sys.stderr)
        return 2
    except StageError as e:
        if isinstance(e.__cause__, (MocapFormatError, DemonstrationError)):
            print(f"error: {e.__cause__}", file=sys.stderr)
            return 2
        print(f"{a.task}: {e} (partial results and report.json in {out}/)", file=sys.stderr)
        return 1
    arts = ", ".join(Path(p).name for k, p in rep.artefacts.items())
    print(f"{a.task}: success in {time.time() - t0:.0f} s ({', '.join(f'{k} {v:.1f} s' for k, v in rep.timings_s.items() if k != 'total')}); "
          f"wrote {arts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
