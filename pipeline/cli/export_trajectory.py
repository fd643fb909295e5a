"""Write a run's trajectory for a real robot's controller (ROS 2): ``trajectory.mcap`` (the JointTrajectory
with the robot's joint names, the executed JointState, the object's planned and executed poses) and
``follow_joint_trajectory_goal.yaml`` (a FollowJointTrajectory goal for ``ros2 action send_goal``), into
RUN_DIR. Exit 0 done, 2 bad input (one line naming the file)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.core.errors import InputError
from pipeline.outputs.ros2_export import export_ros2

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-export-trajectory", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder of run_task.py")
    a = ap.parse_args(argv)
    if not a.run_dir.is_dir():
        print(f"error: {a.run_dir}: no such run folder", file=sys.stderr)
        return 2
    try:
        files = export_ros2(a.run_dir)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {', '.join(str(p) for p in files.values())}")
    return 0
