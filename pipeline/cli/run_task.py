"""One demonstration in, the robot doing the task out: import -> filter -> align -> learn -> plan -> retime
-> execute (PyBullet physics) -> video, everything in one folder (default runs/TASK-<timestamp>/):
report.json, learned.json, ratio.png, tsr.png, path.npz, trajectory.csv, execution.mp4, keyframes.png.

Exit code 0 only when the execution succeeds; 1 when a stage fails (one line says which and why; what was
produced so far stays in the folder); 2 on bad input."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tqdm import tqdm

from tasks import TASK_NAMES, get_task, resolve_task
from pipeline.core.errors import DemonstrationError, InputError, StageError
from pipeline.core.pose_scope import POSE_SCOPE_HELP, POSE_SCOPES
from pipeline.planning.api import DEFAULT_METHOD, METHODS
from pipeline.execution.retiming import Retimer
from pipeline.run import RunConfig, run_task

__all__ = ["main", "parser"]

# no tqdm monitor thread: the exploration forks its helper only from a process with one thread
tqdm.monitor_interval = 0


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="lfd-run", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("task", nargs="?", metavar="TASK", help=f"a task file (path/to/task.toml, or its folder) or a "
                    f"built-in task: {', '.join(TASK_NAMES)}")
    ap.add_argument("--list", action="store_true", help="list the tasks and exit")
    ap.add_argument("--out", type=Path, default=None, metavar="DIR")
    ap.add_argument("--robot", default=None, help="the robot that does it: a built-in robot's name (pr2, panda, ...) "
                    "or a robot file; the task file must place it (default: the task file's [robot])")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--method", choices=METHODS, default=str(DEFAULT_METHOD))
    ap.add_argument("--pose-constraint", choices=POSE_SCOPES, default=None, help=POSE_SCOPE_HELP)
    ap.add_argument("--retimer", choices=(Retimer.TOPPRA.value, Retimer.RUCKIG.value), default=Retimer.TOPPRA.value)
    ap.add_argument("--no-video", action="store_true", help="skip the video and keyframes (faster)")
    ap.add_argument("--timeout-s", type=float, default=180.0, help="planning time limit (default 180 s)")
    ap.add_argument("--demo", type=Path, action="append", default=None, metavar="FILE.csv", help="your own mocap "
                    "export of the task; repeat it to learn from several demonstrations (the pose constraint keeps "
                    "the bounds all of them support)")
    ap.add_argument("--moving-body", default=None, help="rigid body name of the moving object in --demo")
    ap.add_argument("--reference-body", default=None, help="rigid body name of the reference object in --demo")
    ap.add_argument("--fresh", action="store_true", help="ignore the cached learned constraints")
    ap.add_argument("--world-error-mm", type=_triple("--world-error-mm"), default=(0.0, 0.0, 0.0), metavar="DX,DY,DZ",
                    help="move the reference body by this much (mm, in its own frame) in the execution world only: "
                    "planning keeps the nominal model, as with a calibration error")
    ap.add_argument("--world-error-deg", type=_triple("--world-error-deg"), default=(0.0, 0.0, 0.0), metavar="R,P,Y",
                    help="turn the reference body by these roll, pitch, yaw angles (deg) in the execution world")
    ap.add_argument("--export-ros2", action="store_true", help="also write trajectory.mcap (a ROS 2 bag: the "
                    "JointTrajectory, the executed JointState, the object's poses) and follow_joint_trajectory_goal.yaml")
    ap.add_argument("--record", action="store_true", help="also write run.rrd, a 3D recording of the run for the "
                    "Rerun viewer (rerun run.rrd)")
    return ap


def _triple(flag: str):
    """An argparse type: three comma-separated numbers."""
    def parse(text: str) -> tuple:
        parts = [p.strip() for p in text.split(",")]
        try:
            v = tuple(float(p) for p in parts)
        except ValueError:
            v = ()
        if len(v) != 3 or not all(abs(x) < 1e4 for x in v):
            raise argparse.ArgumentTypeError(f"{flag} takes three numbers, like 0.5,0,0 (got {text!r})")
        return v
    return parse


class _Progress:
    """One line per stage from the run, and a tqdm bar for the long stages (learning, execution)."""

    def __init__(self):
        self.bar, self.stage = None, None

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = self.stage = None

    def say(self, line: str) -> None:
        self.close()
        if line:
            print(line, flush=True)

    def update(self, stage: str, done: int, total: int) -> None:
        if self.stage != stage:
            self.close()
            unit = {"learn": "pose", "render": "frame"}.get(stage, "step")
            self.bar, self.stage = tqdm(total=total, desc=f"      {stage}", unit=unit, leave=False, disable=None,
                                        dynamic_ncols=True), stage
        self.bar.update(done - self.bar.n)


def _list_tasks() -> int:
    for n in TASK_NAMES:
        t = get_task(n)
        kind = f"transfer of {t.transfer_of}" if t.transfer_of else "paper task"
        print(f"{n:24s} {kind:26s} {t.description}")
    return 0


def _bad_input(msg) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    a = ap.parse_args(argv)
    if a.list:
        return _list_tasks()
    if a.task is None:
        ap.error("TASK is required (or --list)")
    try:
        task = resolve_task(a.task).for_robot_ref(a.robot)
    except InputError as e:
        return _bad_input(e)
    for f in a.demo or ():
        if not f.exists():
            return _bad_input(f"{f}: no such file")
    if a.timeout_s <= 0:
        ap.error("--timeout-s must be positive")
    who = "" if a.robot is None else f"-{task.robot.name}"
    out = a.out or Path("runs") / f"{task.name}{who}-{time.strftime('%Y%m%d-%H%M%S')}"
    cfg = RunConfig(seed=a.seed, method=a.method, retimer=a.retimer, video=not a.no_video,
                    planning_timeout_s=a.timeout_s, fresh=a.fresh, demo=None if not a.demo else str(a.demo[0]),
                    more_demos=tuple(str(f) for f in (a.demo or [])[1:]),
                    moving_body=a.moving_body, reference_body=a.reference_body, record=a.record, export_ros2=a.export_ros2,
                    world_error_mm=a.world_error_mm, world_error_deg=a.world_error_deg, pose_scope=a.pose_constraint)
    prog = _Progress()
    t0 = time.time()
    print(f"{task.name} ({task.robot.name}): writing into {out}/", flush=True)
    try:
        rep = run_task(task, out, cfg, say=prog.say, bar=prog.update)
    except (DemonstrationError, InputError) as e:
        return _bad_input(e)
    except StageError as e:
        if isinstance(e.__cause__, (DemonstrationError, InputError)):
            return _bad_input(e.__cause__)
        print(f"{task.name}: {e} (partial results and report.json in {out}/)", file=sys.stderr)
        return 1
    finally:
        prog.close()
    arts = ", ".join(Path(p).name for p in rep.artefacts.values())
    times = ", ".join(f"{k} {v:.1f} s" for k, v in rep.timings_s.items() if k != "total")
    print(f"{task.name}: success in {time.time() - t0:.0f} s ({times}); wrote {arts}")
    return 0
