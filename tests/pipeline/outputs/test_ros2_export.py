"""The trajectory for a real controller (:mod:`pipeline.outputs.ros2_export`): the bag reads back with
rosbags, its JointTrajectory is trajectory.csv to 1e-9 under the robot's joint names, and the goal YAML holds
the same points."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader

from pipeline.execution.retiming import Trajectory
from pipeline.outputs.ros2_export import TOPICS, export_ros2, read_trajectory_csv
from robots.robot_file import get_robot


def check_export(run: Path, robot: str) -> None:
    """The run folder's export agrees with its trajectory.csv and motion.npz (also used by the end-to-end
    test of run_task.py --export-ros2)."""
    names, t, q, qd, qdd = read_trajectory_csv(run / "trajectory.csv")
    assert names == list(get_robot(robot).arm_joints)
    with AnyReader([run / "trajectory.mcap"]) as r:
        counts = {k: v.msgcount for k, v in r.topics.items()}
        got = {c.topic: [r.deserialize(raw, c.msgtype) for _, _, raw in r.messages([c])] for c in r.connections}
    with np.load(run / "motion.npz") as z:
        assert counts[TOPICS["joint_states"]] == len(z["joint_times_s"])
        assert counts[TOPICS["executed"]] == len(z["object_times_s"])
        assert counts[TOPICS["planned"]] == len(z["planned_times_s"])
        js = got[TOPICS["joint_states"]][5]
        assert js.name == names and np.array_equal(js.position, z["joint_positions"][5])
    (jt,) = got[TOPICS["trajectory"]]
    assert jt.joint_names == names and len(jt.points) == len(t)
    for X, attr in ((q, "positions"), (qd, "velocities"), (qdd, "accelerations")):
        assert np.abs(np.array([getattr(p, attr) for p in jt.points]) - X).max() <= 1e-9
    tf = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in jt.points])
    assert np.abs(tf - t).max() <= 1e-9
    text = (run / "follow_joint_trajectory_goal.yaml").read_text()
    goal = yaml.safe_load(text)["trajectory"]
    assert goal["joint_names"] == names and len(goal["points"]) == len(t)
    assert np.abs(np.array(goal["points"][-1]["positions"]) - q[-1]).max() <= 1e-9
    assert "ros2 action send_goal" in text


def _fake_run(run: Path, n: int = 50, dof: int = 7):
    """A run folder as run_task writes it, for a trajectory of ``n`` samples."""
    from pipeline.run import _write_trajectory

    rng = np.random.default_rng(0)
    t = np.arange(n) / 1000.0
    q, qd, qdd = (np.cumsum(rng.normal(0, 0.01, (n, dof)), axis=0) for _ in range(3))
    traj = Trajectory(t, q, qd, qdd, "test", np.ones(dof), np.ones(dof))
    spec = get_robot("pr2")
    run.mkdir(parents=True, exist_ok=True)
    _write_trajectory(run / "trajectory.csv", traj, spec.arm_joints, spec.joint_units())
    T = np.repeat(np.eye(4)[None], 10, axis=0)
    T[:, 0, 3] = np.linspace(0, 0.1, 10)
    np.savez(run / "motion.npz", planned_times_s=t[::10], planned_T_world_object=T[:len(t[::10])],
             joint_times_s=np.arange(12) / 240.0, joint_positions=q[:12], joint_velocities=qd[:12],
             object_times_s=np.arange(10) / 30.0, T_world_object=T)
    return traj


def test_a_run_folder_exports_what_it_holds(tmp_path):
    traj = _fake_run(tmp_path / "run")
    export_ros2(tmp_path / "run")
    check_export(tmp_path / "run", "pr2")
    names, t, q, _, _ = read_trajectory_csv(tmp_path / "run" / "trajectory.csv")
    assert np.array_equal(q, traj.q) and np.array_equal(t, traj.t)  # written at full precision


def test_bad_run_folders_are_one_error_line(tmp_path):
    def cli(*a):
        return subprocess.run([sys.executable, "scripts/export_trajectory.py", *map(str, a)], capture_output=True,
                              text=True, timeout=120, cwd=Path(__file__).resolve().parents[3])

    r = cli(tmp_path / "none")
    assert r.returncode == 2 and "no such run folder" in r.stderr
    _fake_run(tmp_path / "run")
    (tmp_path / "run" / "motion.npz").unlink()
    r = cli(tmp_path / "run")
    assert r.returncode == 2 and "motion.npz: no such file" in r.stderr
    assert not (tmp_path / "run" / "trajectory.mcap").exists()
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "trajectory.csv").write_text("time_s,q0_rad,qd0_rad_s\n0,0,0\n")
    (tmp_path / "old" / "motion.npz").write_bytes(b"")
    r = cli(tmp_path / "old")
    assert r.returncode == 2 and "not a trajectory.csv of this version" in r.stderr and "Traceback" not in r.stderr
