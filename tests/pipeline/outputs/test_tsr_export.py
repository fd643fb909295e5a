"""The TSR export loads in the ``tsr`` library (PyPI ``sstsr``) and means what our TSRs mean: on poses
around every guiding TSR and the pose constraint of the five paper tasks, the library's ``contains`` and
``distance`` on the tool pose agree with ours on the object pose."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from mocap_io.transforms import make_pose, rotvec_to_matrix
from pipeline.cli import export_tsr
from pipeline.learning.learn import load_learned
from pipeline.core.tsr import tsr_from_dict
from tasks import PAPER_TASKS, get_task

tsr = pytest.importorskip("tsr", reason="the test extra installs sstsr")
ROOT = Path(__file__).resolve().parents[3]


def _poses(t, rng, n):
    """Poses in and around TSR ``t`` (object poses): samples of it, moved by up to 3 mm and 0.2 rad."""
    out = []
    for _ in range(n):
        T = t.sample(rng, inf_translation_m=0.05)
        d = make_pose(rotvec_to_matrix(rng.normal(scale=0.1, size=3)), rng.normal(scale=0.003, size=3))
        out.append(T @ d if rng.random() < 0.7 else T)
    return out


def _check(ours, theirs, T_tool_object, rng, n=300):
    for T_obj in _poses(ours, rng, n):
        T_tool = T_obj @ np.linalg.inv(T_tool_object)
        d_lib, _ = theirs.TSRs[0].distance(T_tool)
        assert abs(d_lib - ours.distance(T_obj)) < 1e-9
        assert theirs.contains(T_tool) == ours.contains(T_obj, tol=0.0) or abs(ours.distance(T_obj)) < 1e-9


@pytest.mark.parametrize("task_name", PAPER_TASKS)
def test_the_export_loads_in_the_tsr_library_and_agrees_with_ours(task_name, tmp_path, capsys, learned_dir):
    src = learned_dir(task_name) / task_name
    out = tmp_path / f"{task_name}.yaml"
    assert export_tsr.main([str(src), "--out", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    task, learned = get_task(task_name), load_learned(src / "learned.json")
    assert doc["task"] == task_name and len(doc["guiding"]) == len(learned.guiding_ref)
    rng = np.random.default_rng(0)
    pose = tsr.TSRChain.from_yaml(yaml.safe_dump(doc["pose_constraint"]))
    _check(learned.pose_constraint_world, pose, task.T_tool_object, rng)
    for g, ((s, e), ours) in zip(doc["guiding"], learned.guiding_ref):
        assert g["segment"] == [s, e] and (g["chain"] is None) == (ours is None)
        if ours is not None:
            chain = tsr.TSRChain.from_yaml(yaml.safe_dump(g["chain"]))
            _check(ours.in_frame(task.T_world_ref), chain, task.T_tool_object, rng)


def test_json_formats_round_trip(tmp_path, capsys, learned_dir):
    src = learned_dir("insert_nut") / "insert_nut"
    assert export_tsr.main([str(src), "--format", "json", "--out", str(tmp_path / "a.json")]) == 0
    doc = json.loads((tmp_path / "a.json").read_text())
    learned = load_learned(src / "learned.json")
    back = tsr_from_dict(doc["pose_constraint"]["tsrs"][0])
    assert np.array_equal(np.isinf(back.Bw), np.isinf(learned.pose_constraint_world.Bw))
    assert export_tsr.main([str(src), "--format", "sstsr-json", "--out", str(tmp_path / "b.json")]) == 0
    d = json.loads((tmp_path / "b.json").read_text())
    assert d["pose_constraint"]["tsrs"][0]["Bw"][0] == [-1000.0, 1000.0]  # the library takes finite bounds
    assert tsr.TSRChain.from_dict(d["pose_constraint"]).TSRs[0].Bw.shape == (6, 2)


def test_bad_folders_exit_2_with_one_line_and_write_nothing(tmp_path, capsys):
    out = tmp_path / "x.yaml"
    assert export_tsr.main([str(tmp_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "learned.json" in err and err.count("\n") == 1
    (tmp_path / "learned.json").write_text('{"task": "remove_nut", "segments": [[0, 3]]')
    assert export_tsr.main([str(tmp_path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "not a learned.json" in err and err.count("\n") == 1
    assert not out.exists()
