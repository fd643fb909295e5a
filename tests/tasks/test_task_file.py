"""Task files: the built-in ones give the tasks the generator's geometry defines; meshes, URDFs and CoACD;
and every bad file ends in one TaskFileError line naming the file and the key."""
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from tasks import TASK_NAMES, TaskFileError, get_task, load_task_file, resolve_task, with_demo_endpoints
from tasks.meshes import load_body
from tasks.objects import HubDims, LugNutDims

EXAMPLES = Path(__file__).resolve().parents[2] / "tasks" / "examples"


def _volume(body) -> float:
    return sum(ConvexHull(p).volume for p in body.pieces)


@pytest.mark.parametrize("name", TASK_NAMES)
def test_builtin_task_files_load_complete(name):
    t = get_task(name)
    assert t.name == name and t.complete and t.source.name == "task.toml"
    assert t.decomposition and all(r.method == "as-given" for r in t.decomposition)  # exact convex parts
    assert (t.learn_from is None) == (name not in ("remove_nut_obstacle", "insert_nut_lower_right",
                                                   "retrieve_cup_obstacle"))


def test_builtin_geometry_is_the_generators():
    nut = get_task("remove_nut").moving
    gen = LugNutDims().body()
    assert len(nut.pieces) == len(gen.pieces)
    assert np.isclose(_volume(nut), _volume(gen), rtol=1e-9)
    hub = get_task("remove_nut").reference
    assert np.isclose(_volume(hub), _volume(HubDims().body(0.70)), rtol=1e-9)


def test_transfer_task_learns_from_its_source():
    t = get_task("insert_nut_lower_right")
    assert t.learn_task.name == "insert_nut" and t.transfer_of == "insert_nut"
    assert t.learn_task.demo.path.name == "demo.csv" and t.digest != t.learn_task.digest


def test_the_pose_constraint_scope_is_read_and_a_transfer_task_inherits_it(tmp_path):
    """``[learning] pose_constraint``: "task" by default, the file's value when given, and a transfer task's
    is its source's unless it gives its own."""
    f = _user_task(tmp_path)
    assert load_task_file(f).pose_scope == "task"
    f.write_text(f.read_text().replace("[demo]", '[learning]\npose_constraint = "passage"\n\n[demo]', 1))
    assert load_task_file(f).pose_scope == "passage"
    src = load_task_file(f)
    other = f.parent / "other.toml"
    text = f.read_text().split("[demo]")[0].replace('pose_constraint = "passage"', "")
    other.write_text(text.replace("[learning]\n", "") + '[demo]\ntask = "task.toml"\n\n'
                     + "[start]\nxyz_m = [0.0, 0.0, 0.05]\n\n[goal]\nxyz_m = [0.0, 0.0, 0.1]\n")
    t = load_task_file(other)
    assert t.learn_from.source == src.source and t.pose_scope == "passage"
    other.write_text(other.read_text().replace("[demo]", '[learning]\npose_constraint = "off"\n\n[demo]', 1))
    assert load_task_file(other).pose_scope == "off"


def test_resolve_task_takes_names_files_and_folders():
    f = EXAMPLES / "peg_in_hole" / "task.toml"
    assert resolve_task("remove_nut").name == "remove_nut"
    assert resolve_task(f).name == resolve_task(f.parent).name == "peg_in_hole"
    with pytest.raises(Exception, match="unknown task 'nope'"):
        resolve_task("nope")


def test_user_task_takes_start_and_goal_from_its_demonstration():
    t = resolve_task(EXAMPLES / "peg_in_hole")
    assert t.T_ref_start is None and t.T_ref_goal is None and not t.complete
    path = np.repeat(np.eye(4)[None], 5, axis=0)
    path[:, 2, 3] = np.linspace(0.1, 0.0, 5)
    t2 = with_demo_endpoints(t, path)
    assert t2.complete and t2.T_ref_start[2, 3] == 0.1 and t2.T_ref_goal[2, 3] == 0.0


def test_concave_stl_is_decomposed_cached_and_checked(tmp_path):
    block = trimesh.creation.box([80.0, 80.0, 50.0]).difference(trimesh.creation.box([22.0, 22.0, 70.0]))
    block.export(tmp_path / "block.stl")
    body, rep = load_body(tmp_path / "block.stl", "block", 0.001)
    assert rep.method == "coacd" and rep.n_pieces >= 4 and not rep.cached
    assert rep.deviation_m < 5e-5  # boxes decompose exactly
    lo, hi = np.min(np.concatenate(body.pieces), axis=0), np.max(np.concatenate(body.pieces), axis=0)
    assert np.allclose(hi - lo, [0.08, 0.08, 0.05], atol=1e-5)  # millimetres read as metres times 0.001
    again, rep2 = load_body(tmp_path / "block.stl", "block", 0.001)
    assert rep2.cached and len(again.pieces) == len(body.pieces)


def test_convex_hull_of_a_concave_part_shows_as_excess(tmp_path):
    from tasks.meshes import decomposition_deviation
    block = trimesh.creation.box([0.08, 0.08, 0.05]).difference(trimesh.creation.box([0.022, 0.022, 0.07]))
    excess, gap = decomposition_deviation([block], [np.asarray(block.convex_hull.vertices)])
    assert excess > 0.008 and gap < 1e-6  # the hull fills the 22 mm hole: up to 11 mm outside the solid


def test_urdf_object_with_a_box_and_a_mesh(tmp_path):
    trimesh.creation.box([0.02, 0.02, 0.02]).export(tmp_path / "cube.stl")
    (tmp_path / "obj.urdf").write_text(textwrap.dedent("""\
        <robot name="o">
          <link name="base"><collision><origin xyz="0 0 0.05"/><geometry><box size="0.1 0.1 0.1"/></geometry>
          </collision></link>
          <link name="knob"><collision><geometry><mesh filename="cube.stl"/></geometry></collision></link>
          <joint name="j" type="fixed"><parent link="base"/><child link="knob"/><origin xyz="0 0 0.11"/></joint>
        </robot>"""))
    body, rep = load_body(tmp_path / "obj.urdf", "o", 1.0)
    assert rep.method == "as-given" and len(body.pieces) == 2
    top = max(p[:, 2].max() for p in body.pieces)
    assert np.isclose(top, 0.12)


# ------------------------------------------------------------------------------------------ bad files
def _user_task(tmp_path) -> Path:
    """A copy of the peg example: its task file, meshes and demonstration."""
    d = tmp_path / "peg"
    shutil.copytree(EXAMPLES / "peg_in_hole", d)
    return d / "task.toml"


BAD = [  # (what to replace in the peg's task file, with what, what the error names)
    ('geometry = "peg.stl"', 'geometry = "missing.stl"', "[moving] geometry: mesh file"),
    ('mass_kg = 0.12', 'mass_kg = 0.12\ncolour = "red"', "[moving] colour: unknown key"),
    ('mass_kg = 0.12', 'mass_kg = "heavy"', "[moving] mass_kg: must be a float"),
    ('units = "mm"\nmass_kg', 'mass_kg', "[moving] units: missing"),
    ('units = "mm"\nmass_kg', 'units = "furlong"\nmass_kg', "[moving] units: 'furlong' is not one of"),
    ('[grasp]', '[gripper]', "[gripper]: unknown table"),
    ('T_tool_object = { xyz_m = [0.03, 0.0, 0.0]', 'T_tool_object = { xyz_m = [0.03, 0.0]',
     "[grasp.T_tool_object] xyz_m: must be 3"),
    ('name = "pr2"', 'name = "r2d2"', "[robot] name: unknown robot 'r2d2'"),
    ('rotation = [[0, 0, -1], [-1, 0, 0], [0, 1, 0]] }\nrgba', 'rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 2]] }\nrgba',
     "is not a rotation"),
    ('file = "take_vicon.csv"', 'file = "nothere.csv"', "[demo] file: demonstration"),
    ('[demo]', '[demo', "not valid TOML"),
    ('[demo]', '[learning]\npose_constraint = "loose"\n\n[demo]', "[learning] pose_constraint: 'loose' is not one of"),
    ('[demo]', '[learning]\npose_kept = "task"\n\n[demo]', "[learning] pose_kept: unknown key"),
    ('[demo]', '[robots.panda]\nbase = {}\nopening_m = 0.5\n\n[demo]', "[robots.panda] opening_m: 0.5 m is outside"),
    ('[demo]', '[robots.panda]\nbase = {}\nopening_m = 0.085\n\n[demo]',
     "[robots.panda] opening_m: 0.085 m is wider than robot panda's gripper opens (0.08 m)"),
]


@pytest.mark.parametrize("old,new,names", BAD, ids=[b[2][:28] for b in BAD])
def test_bad_task_file_is_one_line_naming_the_file_and_key(tmp_path, old, new, names):
    f = _user_task(tmp_path)
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    with pytest.raises(TaskFileError) as e:
        load_task_file(f)
    msg = str(e.value)
    assert "\n" not in msg and str(f) in msg and names in msg, msg


def test_mesh_without_volume(tmp_path):
    f = _user_task(tmp_path)
    flat = trimesh.Trimesh([[0, 0, 0], [10, 0, 0], [0, 10, 0], [10, 10, 0]], [[0, 1, 2], [1, 3, 2]])
    flat.export(f.parent / "peg.stl")
    with pytest.raises(TaskFileError, match=r"\[moving\] geometry: the geometry has no volume"):
        load_task_file(f)


def test_transfer_task_must_give_its_start_and_goal(tmp_path):
    f = tmp_path / "t" / "task.toml"
    f.parent.mkdir()
    src = (EXAMPLES.parent / "remove_nut_obstacle" / "task.toml").read_text()
    src = src.replace('"../models/', f'"{EXAMPLES.parent}/models/').replace('"../remove_nut/', f'"{EXAMPLES.parent}/remove_nut/')
    f.write_text(src.split("[goal]")[0] + "[camera]" + src.split("[camera]")[1])
    with pytest.raises(TaskFileError, match=r"\[goal\]: missing: a transfer task"):
        load_task_file(f)


def test_run_task_exits_2_on_a_bad_task_file_and_writes_nothing(tmp_path, capsys):
    from pipeline.cli.run_task import main
    f = _user_task(tmp_path)
    f.write_text(f.read_text().replace('units = "mm"\nmass_kg', "mass_kg", 1))
    out = tmp_path / "run"
    assert main([str(f), "--out", str(out), "--no-video"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "units: missing" in err
    assert not out.exists()


KEYS = ["name", "geometry", "units", "mass_kg", "pose", "opening_m", "file", "moving_body", "torso_height_m",
        "rgba", "xyz_m", "description", "T_tool_object"]
VALUES = ['"x"', "1", "-1.5", "true", "[]", "[1, 2]", "{}", '"mm"', '[[1, 0, 0], [0, 1, 0], [0, 0, 1]]', '""']


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzzed_task_files_load_or_fail_with_the_task_file_error(tmp_path, data):
    f = _user_task(tmp_path) if not (tmp_path / "peg").exists() else tmp_path / "peg" / "task.toml"
    lines = (EXAMPLES / "peg_in_hole" / "task.toml").read_text().splitlines()
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(lines) - 1))
        op = data.draw(st.sampled_from(["drop", "value", "key", "dup"]))
        if op == "drop":
            del lines[i]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "value" and "=" in lines[i]:
            lines[i] = lines[i].split("=")[0] + "= " + data.draw(st.sampled_from(VALUES))
        else:
            lines.insert(i, f"{data.draw(st.sampled_from(KEYS))} = {data.draw(st.sampled_from(VALUES))}")
    f.write_text("\n".join(lines) + "\n")
    try:
        load_task_file(f)
    except TaskFileError as e:
        assert "\n" not in str(e) and str(f) in str(e)
