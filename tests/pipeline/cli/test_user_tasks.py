"""A user's own task from files, as the README tells it: new_task.py writes a task file from a take and two
meshes, and run_task.py takes a task file to the end."""
import json
import re
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipeline.cli import new_task, run_task
from tasks import load_task_file
from tests.pipeline.cli.test_scripts import call

EXAMPLES = Path(__file__).resolve().parents[3] / "tasks" / "examples"
PEG = EXAMPLES / "peg_in_hole"


def _new_task_args(out, **over):
    args = {"--demo": PEG / "take_vicon.csv", "--moving-body": "PegRig:peg", "--reference-body": "Fixture:base",
            "--object-mesh": PEG / "peg.stl", "--reference-mesh": PEG / "fixture.stl", "--out": out}
    args.update(over)
    return [x for kv in args.items() for x in kv]


def test_new_task_writes_a_task_file_that_loads_and_a_picture(tmp_path, capsys):
    out = tmp_path / "mine"
    code, so, err = call(new_task.main, *_new_task_args(out), capsys=capsys)
    assert code == 0, err
    assert "units 'mm' assumed" in so and "coacd" in so
    t = load_task_file(out / "task.toml")
    assert t.name == "mine" and t.moving.mass_kg > 0 and t.T_tool_object is not None
    # the reference keeps the mocap's vertical: the hole's axis (ref z) stays horizontal
    assert abs(t.T_world_refbody[2, 2]) < 1e-3
    # and the passage faces the robot: the hole's axis out of the face points towards -x
    assert t.T_world_refbody[0, 2] < -0.8
    img = cv2.imread(str(out / "task.png"))
    assert img is not None and img.shape[1] == 1280


def test_new_task_chooses_a_grasp_the_robot_holds_at_start_and_goal_and_the_task_runs_unedited(tmp_path, capsys):
    """The peg gripped at its origin collides at the start; new_task.py tries grasps until one reaches, and
    the file it writes runs end to end as it is."""
    out = tmp_path / "mine"
    code, so, err = call(new_task.main, *_new_task_args(out), capsys=capsys)
    assert code == 0, err
    k = int(re.search(r"grasp: candidate (\d+) of \d+ reaches", so).group(1))
    assert k >= 2  # the first guess, the tool at the peg's origin, did not reach
    t = load_task_file(out / "task.toml")
    assert new_task._reachable_grasp(out / "task.toml", [(t.T_tool_object, t.gripper_opening_m)]) == 0
    code, so, err = call(run_task.main, out / "task.toml", "--out", tmp_path / "run", "--no-video", capsys=capsys)
    assert code == 0, err + so


def test_new_task_finds_the_cups_handle_where_side_grasps_of_its_body_collide(tmp_path, capsys):
    """The cup starts in its shelf compartment: a grasp of its body from the side or from above hits the
    shelf; the one that reaches holds the handle (a narrow opening)."""
    root = EXAMPLES.parents[0]
    args = {"--demo": root / "retrieve_cup" / "demo.csv", "--moving-body": "cup", "--reference-body": "shelf",
            "--object-mesh": root / "models" / "cup.obj", "--reference-mesh": root / "models" / "shelf.obj",
            "--out": tmp_path / "cup", "--no-picture": None}
    code, so, err = call(new_task.main, *[x for kv in args.items() for x in kv if x is not None], capsys=capsys)
    assert code == 0, err
    assert int(re.search(r"grasp: candidate (\d+) of \d+ reaches", so).group(1)) > len(new_task.BACKOFFS_M) * 4
    t = load_task_file(tmp_path / "cup" / "task.toml")
    assert t.gripper_opening_m < 0.03  # the handle, not the 8 cm body
    assert new_task._reachable_grasp(tmp_path / "cup" / "task.toml", [(t.T_tool_object, t.gripper_opening_m)]) == 0


def test_new_task_takes_an_object_urdf(tmp_path, capsys):
    """An object given as a URDF (its mesh scaled to metres inside) makes a task file that loads."""
    (tmp_path / "peg.stl").write_bytes((PEG / "peg.stl").read_bytes())
    (tmp_path / "peg.urdf").write_text(
        '<?xml version="1.0"?><robot name="peg"><link name="peg"><collision><geometry>'
        '<mesh filename="peg.stl" scale="0.001 0.001 0.001"/></geometry></collision></link></robot>')
    out = tmp_path / "mine"
    code, so, err = call(new_task.main, *_new_task_args(out, **{"--object-mesh": tmp_path / "peg.urdf"}),
                         "--no-picture", capsys=capsys)
    assert code == 0, err
    t = load_task_file(out / "task.toml")
    assert float(np.ptp(np.concatenate(t.moving.pieces), axis=0).max()) == pytest.approx(0.09, abs=0.002)  # 90 mm


def test_new_task_unreadable_mesh_is_one_line_naming_the_option_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "peg.txt").write_text("not a mesh")
    (tmp_path / "bad.stl").write_text("not a mesh")
    for mesh, why in (("peg.txt", "unknown geometry format '.txt'"), ("bad.stl", "has no triangles")):
        out = tmp_path / f"task-{mesh}"
        code, _, err = call(new_task.main, *_new_task_args(out, **{"--object-mesh": tmp_path / mesh}), capsys=capsys)
        assert code == 2 and err.count("\n") == 1, err
        assert err.startswith("error: --object-mesh: ") and why in err, err
        assert not out.exists()


def test_new_task_bad_body_is_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "mine"
    code, _, err = call(new_task.main, *_new_task_args(out, **{"--moving-body": "Peg"}), capsys=capsys)
    assert code == 2 and err.count("\n") == 1
    assert "--moving-body: no rigid body named 'Peg'" in err and "PegRig:peg" in err
    assert not (out / "task.toml").exists()


def test_example_task_runs_end_to_end_from_its_task_file(tmp_path, capsys):
    out = tmp_path / "run"
    code, so, err = call(run_task.main, PEG / "task.toml", "--out", out, "--no-video", capsys=capsys)
    assert code == 0, err + so
    rep = json.loads((out / "report.json").read_text())
    assert rep["success"] and rep["task"] == "peg_in_hole" and rep["task_file"].endswith("task.toml")
    m = rep["execution"]["metrics"]
    assert m["goal_error_mm"] < 2.0 and m["max_penetration_mm"] <= 0.3


def test_a_built_in_task_replays_a_take_recorded_as_a_ros_bag(tmp_path, capsys):
    """remove_nut's take as a VRPN recording would have it (.mcap, /vrpn/<tracker>/pose, the lost frames not
    published), replayed: run_task.py --demo take.mcap --moving-body nut --reference-body hub."""
    import dataclasses

    import mocap_io
    from mocap_io.bag_writer import write_take_bag
    from tasks import demo_path

    take = mocap_io.read(demo_path("remove_nut"))
    names = {"lug_nut": "nut", "hub": "hub"}
    take = dataclasses.replace(take, bodies={names[n]: dataclasses.replace(b, name=names[n])
                                             for n, b in take.bodies.items()})
    bag = write_take_bag(take, tmp_path / "take.mcap")
    out = tmp_path / "run"
    code, so, err = call(run_task.main, "remove_nut", "--demo", bag, "--moving-body", "nut", "--reference-body", "hub",
                         "--no-video", "--out", out, capsys=capsys)
    assert code == 0, err
    rep = json.loads((out / "report.json").read_text())
    assert rep["success"] and rep["execution"]["metrics"]["goal_error_mm"] < 2.0
