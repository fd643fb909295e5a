"""The command-line tools, called in-process through their ``main(argv)``; and every ``scripts/*.py``
entry point started once, as a user starts it (no ``sys.path`` edits: the installed package)."""
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from pipeline.cli import learn, make_demos, run_task, show_task

ROOT = Path(__file__).resolve().parents[3]


def call(main, *args, capsys):
    """``main(args)``'s exit code (an argparse error is exit 2) and its stdout and stderr."""
    try:
        code = main([str(a) for a in args])
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return code, out.out, out.err


def test_every_script_starts_and_explains_itself():
    scripts = sorted((ROOT / "scripts").glob("*.py"))
    assert len(scripts) >= 10
    code = ("import runpy, sys\n"
            "for s in sys.argv[1:]:\n"
            "    sys.argv = [s, '--help']\n"
            "    try:\n"
            "        runpy.run_path(s, run_name='__main__')\n"
            "    except SystemExit as e:\n"
            "        assert e.code in (0, None), (s, e.code)\n")
    r = subprocess.run([sys.executable, "-c", code, *map(str, scripts)], capture_output=True, text=True,
                       timeout=300, cwd=ROOT / "scripts")
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.count("usage:") == len(scripts)
    assert "pybullet build time" not in r.stdout + r.stderr


def test_show_task_renders_a_clear_picture(tmp_path, capsys):
    out = tmp_path / "pic.png"
    code, _, err = call(show_task.main, "insert_nut_lower_right", "--out", out, "--width", 320, capsys=capsys)
    assert code == 0, err
    img = cv2.imread(str(out))
    assert img is not None and img.shape[1] == 640  # two views side by side
    body = img[80:]
    assert body.std() > 20  # not blank
    # the demonstrated path is drawn in orange (BGR ~ (0, 140, 255))
    orange = (np.abs(body[..., 0].astype(int) - 0) < 40) & (np.abs(body[..., 1].astype(int) - 140) < 40) & (body[..., 2] > 200)
    assert orange.sum() > 50


def test_show_task_rejects_an_unknown_task(tmp_path, capsys):
    code, _, err = call(show_task.main, "fly_to_the_moon", "--out", tmp_path / "x.png", capsys=capsys)
    assert code == 2
    assert err.count("\n") == 1 and "unknown task 'fly_to_the_moon'" in err and "hang_tire" in err
    assert not (tmp_path / "x.png").exists()


def test_make_demos_writes_the_same_files(tmp_path, capsys):
    code, _, err = call(make_demos.main, "retrieve_cup", "--out", tmp_path, capsys=capsys)
    assert code == 0, err
    assert (tmp_path / "retrieve_cup" / "demo.csv").read_bytes() == (ROOT / "tasks" / "retrieve_cup" / "demo.csv").read_bytes()
    code, _, err = call(make_demos.main, "remove_nut_obstacle", "--out", tmp_path, capsys=capsys)
    assert code == 2 and "not a paper task" in err


def test_learn_writes_the_artefacts_and_fails_cleanly(tmp_path, capsys):
    code, out, err = call(learn.main, "retrieve_cup", "--out", tmp_path, capsys=capsys)
    assert code == 0, err
    for f in ("learned.json", "ratio.png", "tsr.png"):
        assert (tmp_path / f).stat().st_size > 1000
    code, _, err = call(learn.main, "remove_nut", "--out", tmp_path / "x", "--demo", ROOT / "tasks" / "remove_nut" / "demo.csv",
                        "--moving-body", "wrench", capsys=capsys)
    assert code == 2 and "no rigid body named 'wrench'" in err and not (tmp_path / "x").exists()
    assert [ln for ln in err.splitlines() if ln.strip()] == [err.strip()]  # one line


def test_run_task_lists_and_rejects_bad_input(tmp_path, capsys):
    code, out, _ = call(run_task.main, "--list", capsys=capsys)
    assert code == 0 and len(out.strip().splitlines()) == 8 and "hang_tire" in out
    code, _, err = call(run_task.main, "fly_to_the_moon", "--out", tmp_path / "x", capsys=capsys)
    assert code == 2 and "unknown task" in err
    code, _, err = call(run_task.main, "remove_nut", "--demo", tmp_path / "missing.csv", "--out", tmp_path / "y",
                        capsys=capsys)
    assert code == 2 and "missing.csv" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("Format Version,1.23\nnot,a,motive,file\n")
    code, _, err = call(run_task.main, "remove_nut", "--demo", bad, "--out", tmp_path / "z", capsys=capsys)
    assert code == 2 and "bad.csv" in err
    errors = [ln for ln in err.splitlines() if "error" in ln]
    assert len(errors) == 1 and errors[0].startswith("error: ") and "bad.csv" in errors[0]
    assert not (tmp_path / "z" / "learned.json").exists()
    with pytest.raises(SystemExit):
        run_task.main(["remove_nut", "--timeout-s", "0"])


def test_run_task_reports_the_failing_stage(tmp_path, capsys):
    out = tmp_path / "run"
    code, _, err = call(run_task.main, "remove_nut", "--out", out, "--timeout-s", 0.001, "--no-video", capsys=capsys)
    assert code == 1
    assert "stage plan failed" in err
    rep = json.loads((out / "report.json").read_text())
    assert rep["failed_stage"] == "plan" and not rep["success"]
    assert (out / "learned.json").exists() and (out / "ratio.png").exists()  # what was done is kept
    assert not (out / "path.npz").exists()


def test_run_task_succeeds_end_to_end(tmp_path, capsys):
    """The main job's success path, without the video: every stage runs, report.json says so, and every
    artefact it names exists."""
    out = tmp_path / "run"
    code, stdout, err = call(run_task.main, "retrieve_cup", "--out", out, "--no-video", "--record", "--export-ros2",
                             capsys=capsys)
    assert code == 0, err
    rep = json.loads((out / "report.json").read_text())
    assert rep["success"] and rep["failed_stage"] is None and rep["reason"] == ""
    assert set(rep["timings_s"]) == {"demonstration", "learn", "plan", "retime", "execute", "total"}
    assert rep["planning"]["status"] == "success" and rep["planning"]["method"] == "cbirrt-guiding-pose"
    assert rep["retiming"]["retimer"] == "toppra" and rep["retiming"]["limit_ratios"]["velocity"] <= 1.0 + 1e-3
    m = rep["execution"]["metrics"]
    assert rep["execution"]["success"] and m["goal_error_mm"] < 2.0 and m["max_tilt_deg"] <= m["tilt_limit_deg"]
    for name, f in rep["artefacts"].items():
        assert Path(f).exists(), name
    assert {"learned", "path", "trajectory", "report", "page", "recording", "motion", "ros2_bag",
            "ros2_goal"} <= set(rep["artefacts"])
    from tests.pipeline.outputs.test_ros2_export import check_export

    check_export(out, "pr2")
    from tests.pipeline.outputs.test_recording import entities

    assert {"/plan/path", "/execution/object", "/world/reference"} <= entities(out / "run.rrd")
    assert "[5/5] execute: success" in stdout


def test_the_same_seed_gives_the_same_bytes(tmp_path, capsys):
    """Two runs with one seed, learning afresh each time: the same learned constraints (timing fields
    aside), the same path and the same trajectory file."""
    runs = [tmp_path / "a", tmp_path / "b"]
    for out in runs:
        code, _, err = call(run_task.main, "retrieve_cup", "--seed", 3, "--no-video", "--fresh", "--out", out,
                            capsys=capsys)
        assert code == 0, err

    def learned(out):
        d = json.loads((out / "learned.json").read_text())
        d.pop("timings_s")
        # how long exploration took, and so whether helper processes started, depends on the machine
        for k in ("exploration_wall_s", "exploration_processes"):
            d["meta"].pop(k)
        return d

    a, b = runs
    assert learned(a) == learned(b)
    with np.load(a / "path.npz") as pa, np.load(b / "path.npz") as pb_:
        assert pa.files == pb_.files and all(np.array_equal(pa[k], pb_[k]) for k in pa.files)
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()


def test_a_world_off_its_model_jams_and_stops_cleanly(tmp_path, capsys):
    """The hub 4 mm off where planning put it (four times the nut's clearance), in the execution world
    only: the nut meets the stud, the arm stops, and the run fails at execute with the numbers; nothing
    explodes and nothing sinks in."""
    out = tmp_path / "run"
    code, _, err = call(run_task.main, "insert_nut", "--no-video", "--world-error-mm", "4,0,0", "--out", out,
                        capsys=capsys)
    assert code == 1
    rep = json.loads((out / "report.json").read_text())
    assert rep["failed_stage"] == "execute" and rep["world_error"] == {"mm": [4.0, 0.0, 0.0], "deg": [0.0, 0.0, 0.0]}
    assert "met the hub" in rep["reason"] and "N of contact force" in rep["reason"] and "the arm stopped" in rep["reason"]
    m = rep["execution"]["metrics"]
    assert m["jam"] == rep["reason"] and not m["released"] and m["rest_error_mm"] is None
    assert m["max_penetration_mm"] < 1.0 and m["goal_error_mm"] < 100.0  # stopped where it met the stud
    code, _, err = call(run_task.main, "insert_nut", "--world-error-mm", "4,0", "--out", tmp_path / "x", capsys=capsys)
    assert code == 2 and "--world-error-mm takes three numbers" in err


def test_plan_writes_the_path_and_its_report(tmp_path, capsys, learned_dir):
    from pipeline.cli import plan

    code, out, err = call(plan.main, "remove_nut", "--learned", learned_dir("remove_nut") / "remove_nut",
                          "--out", tmp_path, capsys=capsys)
    assert code == 0, err
    rep = json.loads((tmp_path / "plan.json").read_text())
    with np.load(tmp_path / "path.npz") as d:
        assert d["path"].shape == (rep["n_waypoints"], 7) and bool(d["validated"])
    assert rep["status"] == "success" and "success in" in out
    code, _, err = call(plan.main, "remove_nut", "--learned", tmp_path / "nowhere", "--out", tmp_path / "x",
                        capsys=capsys)
    assert code == 2 and err.startswith("error: ") and "nowhere" in err
