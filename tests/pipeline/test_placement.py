"""The base search: a small grid on remove_nut finds a Panda base from which the planner solves the task,
and the table it writes into a task file loads back as that robot's placement."""
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np

from pipeline.learning.cache import learned_for_task
from pipeline.cli.place_robot import placement_table, write_placement
from pipeline.placement import PlacementConfig, place_robot
from tasks import RobotPlacement, load_task_file, resolve_task, with_demo_endpoints

ROOT = Path(__file__).resolve().parents[2]


def test_a_small_search_finds_a_base_that_plans(learned_dir):
    task = resolve_task("remove_nut")
    learned = learned_for_task(task, learned_dir("remove_nut") / "remove_nut").constraints
    task = with_demo_endpoints(task, learned.T_ref_obj)
    t = replace(task, robot=RobotPlacement("panda", np.eye(4), {}, ""))
    cfg = PlacementConfig(distances_m=(0.45, 0.9), turns_deg=(0.0,), heights_above_base_m=(0.1,), planned=2,
                          seeds=1, timeout_s=20.0)
    res = place_robot(t, learned, np.random.default_rng(0), cfg)
    assert res is not None and res.tried == 2 and res.screened >= 1
    assert np.isclose(np.linalg.norm(res.T_world_base[:2, 3] - (task.T_world_ref[:2, 3])), 0.45, atol=0.15)


def test_the_written_table_is_the_robots_placement(tmp_path):
    shutil.copytree(ROOT / "tasks" / "models", tmp_path / "models")
    shutil.copytree(ROOT / "tasks" / "remove_nut", tmp_path / "remove_nut")
    f = tmp_path / "remove_nut" / "task.toml"
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.4, 0.25]
    before = [line for line in f.read_text().splitlines() if line.lstrip().startswith("#")]
    write_placement(f, "panda", placement_table(T))  # replaces the table that is there
    write_placement(f, "kinova", placement_table(T))
    t = load_task_file(f)
    assert t.robot_names == ("pr2", "panda", "kinova")
    assert np.allclose(t.for_robot("panda").T_world_base, T, atol=1e-4)
    assert f.read_text().count("[robots.panda]") == 1
    assert [line for line in f.read_text().splitlines() if line.lstrip().startswith("#")] == before  # comments kept
