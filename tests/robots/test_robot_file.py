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
