"""A run's trajectory in the form a real robot's controller takes (ROS 2), written into the run folder:

- ``trajectory.mcap``, a ROS 2 bag (MCAP) with ``trajectory_msgs/JointTrajectory`` on ``/joint_trajectory``
  (the robot's joint names from its URDF, positions, velocities, accelerations and time_from_start: every
  row of ``trajectory.csv``), the executed ``sensor_msgs/JointState`` on ``/joint_states`` at the
  control rate, and the object's planned and executed poses as ``geometry_msgs/PoseStamped`` on
  ``/object/planned_pose`` and ``/object/executed_pose`` (frame ``world``, the task's world);
- ``follow_joint_trajectory_goal.yaml``: the same trajectory as a ``control_msgs/action/FollowJointTrajectory``
  goal, for ``ros2 action send_goal``.

Bag times start at 0 (the start of the trajectory). The inputs are the run's ``trajectory.csv`` and
``motion.npz``; the bag is written with ``rosbags`` (no ROS installed).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from mocap_io.atomic import atomic_write_text
from mocap_io.bag_writer import BagMessage, header_msg, pose_msg, ros_duration, sec_nanosec, write_messages
from mocap_io.ros_types import POSE_STAMPED, typestore
from mocap_io.transforms import matrix_to_quat
from pipeline.core.errors import InputError

__all__ = ["export_ros2", "read_trajectory_csv", "TOPICS"]

TOPICS = {"trajectory": "/joint_trajectory", "joint_states": "/joint_states", "planned": "/object/planned_pose",
          "executed": "/object/executed_pose"}
_UNIT_SUFFIXES = ("_rad", "_m")
#: floats parsed to the bit: pandas 3 does so by default; pandas 2 needs float_precision="round_trip"
_EXACT = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}


def read_trajectory_csv(path: Path) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(joint names, times (N,), positions, velocities, accelerations (N, dof)) of a run's ``trajectory.csv``,
    every number as written (round-trip precision)."""
    try:
        df = pd.read_csv(path, **_EXACT)
    except (OSError, ValueError, pd.errors.ParserError) as e:
        raise InputError(f"{path}: cannot read the trajectory ({e})") from None
    pos = [c for c in df.columns if c.endswith(_UNIT_SUFFIXES)]
    names = [c.rsplit("_", 1)[0] for c in pos]
    need = ["time_s"] + pos + [f"{c}_s" for c in pos] + [f"{c}_s2" for c in pos]
    missing = [c for c in need if c not in df.columns]
    if not pos or missing:
        raise InputError(f"{path}: not a trajectory.csv of this version (missing {', '.join(missing) or 'joint columns'}); "
                         "run the task again")
    X = df[need].to_numpy(dtype=float)
    n = len(pos)
    c = np.ascontiguousarray
    return names, c(X[:, 0]), c(X[:, 1:1 + n]), c(X[:, 1 + n:1 + 2 * n]), c(X[:, 1 + 2 * n:])


def _trajectory_msg(store, names, t, q, qd, qdd):
    T = store.types
    c = np.ascontiguousarray
    pts = [T["trajectory_msgs/msg/JointTrajectoryPoint"](positions=c(q[k]), velocities=c(qd[k]), accelerations=c(qdd[k]),
                                                         effort=np.zeros(0), time_from_start=ros_duration(store, t[k]))
           for k in range(len(t))]
    return T["trajectory_msgs/msg/JointTrajectory"](header=header_msg(store, 0.0, ""), joint_names=list(names),
                                                    points=pts)


def _pose_msgs(store, topic: str, times, poses) -> list[BagMessage]:
    stamped = store.types[POSE_STAMPED]
    return [BagMessage(topic, POSE_STAMPED, int(round(t * 1e9)),
                       stamped(header=header_msg(store, t, "world"), pose=pose_msg(store, P[:3, 3], matrix_to_quat(P[:3, :3]))))
            for t, P in zip(times, poses)]


def _joint_states(store, names, times, q, qd) -> list[BagMessage]:
    T = store.types
    return [BagMessage(TOPICS["joint_states"], "sensor_msgs/msg/JointState", int(round(t * 1e9)),
                       T["sensor_msgs/msg/JointState"](header=header_msg(store, t, ""),
                                                       name=list(names), position=np.ascontiguousarray(q[k], dtype=float),
                                                       velocity=np.ascontiguousarray(qd[k], dtype=float), effort=np.zeros(0)))
            for k, t in enumerate(times)]


def _goal_yaml(names, t, q, qd, qdd) -> str:
    def stamp(x):
        return dict(zip(("sec", "nanosec"), sec_nanosec(x)))

    points = [{"positions": q[k].tolist(), "velocities": qd[k].tolist(), "accelerations": qdd[k].tolist(),
               "effort": [], "time_from_start": stamp(t[k])} for k in range(len(t))]
    goal = {"trajectory": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, "joint_names": list(names),
                           "points": points}, "goal_time_tolerance": {"sec": 1, "nanosec": 0}}
    head = ("# control_msgs/action/FollowJointTrajectory goal, written by pipeline.outputs.ros2_export; send it with\n"
            "#   ros2 action send_goal /joint_trajectory_controller/follow_joint_trajectory \\\n"
            "#     control_msgs/action/FollowJointTrajectory \"$(cat follow_joint_trajectory_goal.yaml)\"\n")
    return head + yaml.safe_dump(goal, default_flow_style=None, sort_keys=False, width=100000)


def export_ros2(run_dir: Path) -> dict[str, Path]:
    """Write ``trajectory.mcap`` and ``follow_joint_trajectory_goal.yaml`` into ``run_dir`` (see the module);
    their paths. Raises :class:`InputError` naming the missing or unreadable file."""
    run = Path(run_dir)
    csv_path, motion_path = run / "trajectory.csv", run / "motion.npz"
    for f in (csv_path, motion_path):
        if not f.is_file():
            raise InputError(f"{f}: no such file: a run folder that reached execution has it")
    names, t, q, qd, qdd = read_trajectory_csv(csv_path)
    try:
        with np.load(motion_path) as z:
            m = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise InputError(f"{motion_path}: cannot read it ({e})") from None
    store = typestore(False)
    msgs = [BagMessage(TOPICS["trajectory"], "trajectory_msgs/msg/JointTrajectory", 0,
                       _trajectory_msg(store, names, t, q, qd, qdd))]
    msgs += _joint_states(store, names, m["joint_times_s"], m["joint_positions"], m["joint_velocities"])
    msgs += _pose_msgs(store, TOPICS["planned"], m["planned_times_s"], m["planned_T_world_object"])
    msgs += _pose_msgs(store, TOPICS["executed"], m["object_times_s"], m["T_world_object"])
    bag = write_messages(msgs, run / "trajectory.mcap", storage="mcap")
    goal = atomic_write_text(run / "follow_joint_trajectory_goal.yaml", _goal_yaml(names, t, q, qd, qdd))
    return {"ros2_bag": bag, "ros2_goal": goal}
