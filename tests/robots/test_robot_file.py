"""Robot files: the built-in robots load, and a bad file gets one line naming the file, the key and what
is wrong (exit 2 from the command-line tools)."""
from pathlib import Path

import numpy as np
import pytest

from robots.robot_file import ROBOT_NAMES, RobotFileError, get_robot, load_robot_file, resolve_robot

PANDA = (Path(__file__).resolve().parents[2] / "robots" / "panda.toml").read_text()


def _write(tmp_path, text: str) -> Path:
    f = tmp_path / "arm.toml"
    f.write_text(text)
    return f


def test_builtin_robots_load_with_their_arms():
    assert {"pr2", "panda"} <= set(ROBOT_NAMES)
    pr2, panda = get_robot("pr2"), get_robot("panda")
    assert pr2.dof == panda.dof == 7
    assert pr2.fixed["torso_lift_joint"] == pytest.approx(0.2)
    assert panda.gripper.max_opening_m == pytest.approx(0.08)
    assert not np.allclose(panda.T_link_tool, np.eye(4))  # the project's tool frame in panda_hand_tcp


def test_a_copy_of_a_robot_file_elsewhere_loads(tmp_path):
    spec = load_robot_file(_write(tmp_path, PANDA))
    assert spec.name == "panda" and spec.file == (tmp_path / "arm.toml").resolve()
    assert resolve_robot(str(tmp_path / "arm.toml")).digest == spec.digest


@pytest.mark.parametrize("old,new,match", [
    ('tool = "panda_hand_tcp"', 'tool = "panda_hand_tpc"', r"\[arm\] tool: no link 'panda_hand_tpc' in panda.urdf"),
    ('"panda_joint7"]', '"panda_finger_joint1"]',
     r"\[arm\] joints: .*'panda_finger_joint1' is not on the chain"),
    ('"panda_joint7"]', '"panda_joint77"]', r"\[arm\] joints: no joint 'panda_joint77' in panda.urdf"),
    ('path = "robots/panda_description/urdf/panda.urdf"', 'path = "robots/panda_description/urdf/nope.urdf"',
     r"\[urdf\] path: package 'example-robot-data' has no file ending in"),
    ('package = "example-robot-data"', 'package = "no-such-robot-package"', r"\[urdf\] package: .*not installed"),
    ('rest = [0.0, -0.785,', 'rest = [9.0, -0.785,', r"\[arm\] rest: panda_joint1 = 9.000 rad is outside its limits"),
    ('max_opening_m = 0.08', 'max_opening_m = "wide"', r"\[gripper\] max_opening_m: must be a float"),
    ('[limits]', '[limit]', r"limit: unknown table"),
])
def test_a_bad_robot_file_names_the_file_key_and_reason(tmp_path, old, new, match):
    assert old in PANDA
    f = _write(tmp_path, PANDA.replace(old, new, 1))
    with pytest.raises(RobotFileError, match=match) as e:
        load_robot_file(f)
    assert str(f.resolve()) in str(e.value) and "\n" not in str(e.value)


def test_unknown_robot_name():
    with pytest.raises(RobotFileError, match=r"unknown robot 'ur99'; robots: .*panda.*pr2"):
        get_robot("ur99")


URDF = """<robot name="two_link">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="upper"><collision><origin xyz="0.15 0 0"/><geometry><mesh filename="meshes/bar.stl"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="fore"><collision><origin xyz="0.15 0 0"/><geometry><mesh filename="meshes/bar.stl"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="hand"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10" velocity="1"/></joint>
  <joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/><origin xyz="0.3 0 0"/>
    <axis xyz="0 0 1"/><limit effort="10" velocity="1"/></joint>
  <joint name="wrist" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""


def test_your_own_arm_from_a_urdf_file_with_relative_meshes(tmp_path, client):
    """A robot file beside its URDF, meshes relative to it, no gripper: it loads, its kinematics agree with
    PyBullet's, and its IK reaches a pose."""
    import trimesh

    from robots.robot import Robot

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box([0.3, 0.04, 0.04]).export(tmp_path / "meshes" / "bar.stl")
    (tmp_path / "arm.urdf").write_text(URDF)
    f = _write(tmp_path, '[robot]\nname = "two_link"\n[urdf]\nfile = "arm.urdf"\n[arm]\ntool = "hand"\n'
                         'joints = ["shoulder", "elbow"]\nrest = [0.3, 0.5]\n')
    spec = load_robot_file(f)
    assert spec.gripper is None and list(spec.kinematics().continuous) == [False, True]
    robot = Robot.load(client, spec)
    q = np.array([0.4, -0.7])
    robot.set_arm(q)
    assert np.allclose(robot.fk(q), robot.pybullet_tool_pose(), atol=1e-9)
    x = robot.fk(q)[:3, 3]
    assert np.isclose(np.hypot(x[0], x[1]), np.hypot(0.3 + 0.3 * np.cos(-0.7), 0.3 * np.sin(-0.7)))
    r = robot.ik(robot.fk(np.array([-0.2, 1.1])), np.random.default_rng(0))
    assert r.success


def test_a_mesh_the_urdf_names_but_that_is_missing(tmp_path):
    (tmp_path / "arm.urdf").write_text(URDF)
    f = _write(tmp_path, '[robot]\nname = "two_link"\n[urdf]\nfile = "arm.urdf"\n[arm]\ntool = "hand"\n'
                         'joints = ["shoulder", "elbow"]\nrest = [0.3, 0.5]\n')
    with pytest.raises(RobotFileError, match=r"arm.urdf: mesh 'meshes/bar.stl' not found"):
        load_robot_file(f)


def test_the_base_pose_places_the_arm_root(tmp_path, client):
    """``[arm] root``: a task's base pose places that link (here one 0.1 m above the URDF's root), and a root
    that moves with the arm is refused."""
    from mocap_io.transforms import make_pose, rpy_to_matrix
    from robots.robot import Robot

    (tmp_path / "meshes").mkdir()
    import trimesh
    trimesh.creation.box([0.3, 0.04, 0.04]).export(tmp_path / "meshes" / "bar.stl")
    urdf = URDF.replace('<joint name="shoulder" type="revolute"><parent link="base"/>',
                        '<link name="mount"/><joint name="mount_joint" type="fixed"><parent link="base"/>'
                        '<child link="mount"/><origin xyz="0 0 0.1"/></joint>'
                        '<joint name="shoulder" type="revolute"><parent link="mount"/>')
    (tmp_path / "arm.urdf").write_text(urdf)
    body = ('[robot]\nname = "two_link"\n[urdf]\nfile = "arm.urdf"\n[arm]\ntool = "hand"\nroot = "{}"\n'
            'joints = ["shoulder", "elbow"]\nrest = [0.3, 0.5]\n')
    spec = load_robot_file(_write(tmp_path, body.format("mount")))
    T = make_pose(rpy_to_matrix(np.array([0.0, 0.0, 0.7])), [1.0, 2.0, 0.5])
    robot = Robot.load(client, spec, T)
    q = np.zeros(2)
    robot.set_arm(q)
    assert np.allclose(robot.model().joint_origins(q)[0], T[:3, 3], atol=1e-9)  # the shoulder sits on the mount
    assert np.allclose(robot.fk(q), robot.pybullet_tool_pose(), atol=1e-9)
    robot.set_base(T)
    assert np.allclose(robot.fk(q), robot.pybullet_tool_pose(), atol=1e-9)
    with pytest.raises(RobotFileError, match=r"\[arm\] root: 'fore' moves with the arm joint 'elbow'"):
        load_robot_file(_write(tmp_path, body.format("fore")))


def test_the_key_of_a_robot_is_its_content_not_where_it_is(tmp_path, monkeypatch):
    """A copy of a robot file at another path, and the same package installed elsewhere, keep the key: a
    fresh install finds the shipped self-collision pairs instead of sampling 3,000 configurations again."""
    import shutil

    import robots.self_collision as sc
    from robots.robot_file import load_robot_file

    for name in ROBOT_NAMES:
        spec = get_robot(name)
        copy = tmp_path / name / f"{name}.toml"
        copy.parent.mkdir()
        shutil.copy(spec.file, copy)
        assert load_robot_file(copy).digest == spec.digest, name
        monkeypatch.setattr(sc, "_compute", lambda *a, **k: pytest.fail("sampled again"))
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "empty_cache"))  # nothing but the shipped file
        d = sc.self_collision_pairs(load_robot_file(copy))
        assert d["key"]["robot_digest"] == spec.digest and d["check"]
