"""The one TOML reader and writer (:mod:`pipeline.core.toml_io`): edits keep every comment and line, values
round-trip through the task-file readers, and bad files are one line naming the file."""
import tomllib

import numpy as np
import pytest

from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.errors import TaskFileError
from pipeline.core.tables import Table, pose_table
from pipeline.core.toml_io import DELETE, Append, edit_toml, pose_text, read_toml, toml_item

DOC = '''# a task file
[task]
name = "a"  # its name
# the description follows
description = "d"

[[obstacles]]
name = "post"
pose = { xyz_m = [1, 2, 3] }

[grasp]
# the tool frame in the object's frame
T_tool_object = { xyz_m = [0, 0, 0] }
opening_m = 0.03
'''


def _comments(text):
    return [line.split("#", 1)[1] for line in text.splitlines() if "#" in line]


def test_an_edit_keeps_every_comment_and_sets_nested_keys():
    out = edit_toml(DOC, {"task.name": "b", "obstacles.0.pose.xyz_m": [4, 5, 6], "robots.panda.base": {"x": 1}})
    doc = tomllib.loads(out)
    assert doc["task"] == {"name": "b", "description": "d"}
    assert doc["obstacles"][0]["pose"]["xyz_m"] == [4, 5, 6] and doc["robots"]["panda"]["base"] == {"x": 1}
    assert _comments(out) == _comments(DOC)


def test_delete_append_and_an_end_of_line_comment():
    out = edit_toml(DOC, {"grasp.T_tool_object": DELETE, "obstacles": Append([{"name": "b"}, {"name": "c"}]),
                          "grasp.opening_m": 0.05}, comments={"grasp.opening_m": "wider"})
    doc = tomllib.loads(out)
    assert "T_tool_object" not in doc["grasp"] and doc["grasp"]["opening_m"] == 0.05
    assert [o["name"] for o in doc["obstacles"]] == ["post", "b", "c"]  # after the ones it had
    assert "opening_m = 0.05 # wider" in out.replace("  #", " #")


@pytest.mark.parametrize("rotation", ["rpy_deg", "rotation"])
@pytest.mark.parametrize("rpy_deg", [(0, 0, 0), (10, -20, 170), (-179.9, 89.0, 45), (30, -89.99, -120)])
def test_a_written_pose_reads_back_as_the_same_pose(rotation, rpy_deg):
    T = make_pose(rpy_to_matrix(np.radians(rpy_deg)), [0.1234567, -2.5, 1e-9])
    text = edit_toml("", {"start": toml_item(pose_text(T, rotation))})
    back = pose_table(Table(tomllib.loads(text)["start"], "f.toml", "start"))
    assert np.allclose(back, T, atol=2e-6)


def test_bad_files_are_one_line_naming_the_file(tmp_path):
    with pytest.raises(TaskFileError, match=r"nope\.toml: no such task file"):
        read_toml(tmp_path / "nope.toml", TaskFileError, "task file")
    f = tmp_path / "bad.toml"
    f.write_text("[task\nname = 1\n")
    with pytest.raises(TaskFileError, match=r"bad\.toml: not valid TOML") as e:
        read_toml(f, TaskFileError, "task file")
    assert "\n" not in str(e.value)
    f.write_bytes(b"name = \"\xff\"\n")
    with pytest.raises(TaskFileError, match="not valid TOML"):
        read_toml(f, TaskFileError, "task file")
