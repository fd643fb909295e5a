"""Choosing the robot from the command line: a robot the task places plans and runs with the same learned
constraints; an unknown robot, a bad robot file or an unplaced robot is bad input (exit 2, one line); a
base from which the task cannot be reached is exit 1 with the distance."""
import re
import shutil
from pathlib import Path

from pipeline.cli import plan, run_task
from tasks import resolve_task
from tests.pipeline.cli.test_scripts import call

ROOT = Path(__file__).resolve().parents[3]


def test_every_builtin_task_places_the_panda_and_learns_once():
    for name in ("hang_tire", "unhang_tire", "remove_nut", "insert_nut", "retrieve_cup", "remove_nut_obstacle",
                 "insert_nut_lower_right", "retrieve_cup_obstacle"):
        t = resolve_task(name)
        assert t.robot_names[:2] == ("pr2", "panda"), name
        p = t.for_robot("panda")
        assert p.robot.name == "panda" and p.digest == t.digest  # one learned.json for both robots
        assert p.T_world_base[2, 3] > 0.01 and p.camera is not t.camera  # on a pedestal, filmed from its side


def test_the_panda_plans_remove_nut_with_the_learned_constraints(tmp_path, capsys, learned_dir):
    code, out, err = call(plan.main, "remove_nut", "--robot", "panda", "--learned", learned_dir("remove_nut") / "remove_nut",
                          "--timeout-s", "60", "--out", tmp_path, capsys=capsys)
    assert code == 0, err
    assert "success" in out and (tmp_path / "path.npz").exists()


def test_unknown_robot_and_unplaced_robot_are_bad_input(tmp_path, capsys):
    code, _, err = call(run_task.main, "remove_nut", "--robot", "ur99", "--no-video", "--out", tmp_path / "a",
                        capsys=capsys)
    assert code == 2 and "unknown robot 'ur99'" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "arm.toml"
    bad.write_text((ROOT / "robots" / "panda.toml").read_text().replace('tool = "panda_hand_tcp"', 'tool = "hand"'))
    code, _, err = call(run_task.main, "remove_nut", "--robot", bad, "--no-video", "--out", tmp_path / "b",
                        capsys=capsys)
    assert code == 2 and f"{bad}: [arm] tool: no link 'hand'" in err
    assert not (tmp_path / "b").exists()


def test_a_base_out_of_reach_exits_1_with_the_distance(tmp_path, capsys, learned_dir):
    shutil.copytree(ROOT / "tasks" / "models", tmp_path / "models")
    shutil.copytree(ROOT / "tasks" / "remove_nut", tmp_path / "remove_nut")
    f = tmp_path / "remove_nut" / "task.toml"
    text = f.read_text()
    text = re.sub(r"(\[robots\.panda\]\nbase = \{ xyz_m = \[)[-0-9.]+", r"\g<1>2.5", text)
    f.write_text(text)
    code, _, err = call(plan.main, f, "--robot", "panda", "--learned", learned_dir("remove_nut") / "remove_nut", "--out", tmp_path / "p",
                        capsys=capsys)
    assert code == 1
    assert re.search(r"start pose: [0-9.]+ cm and [0-9.]+ deg outside the reach of the panda arm", err), err
