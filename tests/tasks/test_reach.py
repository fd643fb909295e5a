"""The PR2 can do every task: start and goal configurations exist and are collision-free, and every
pose of the demonstrated path has an IK solution close to its neighbour's."""
import json

import numpy as np
import pytest

from tasks import PAPER_TASKS, TASK_NAMES, build_scene, demo_truth_path, get_task
from tasks.generators import noiseless_path
from tasks.reach import start_goal_configurations, track_path_from_any


@pytest.mark.parametrize("name", TASK_NAMES)
def test_start_and_goal_configurations(client, rng, name):
    task = get_task(name)
    scene = build_scene(task, client, with_robot=True)
    sg = start_goal_configurations(scene, rng, n_solutions=2)
    for what in ("start", "goal"):
        assert sg[what], f"{name}: no collision-free IK solution for the {what}"
        for q in sg[what]:
            T_obj = scene.robot.fk(q) @ task.T_tool_object
            target = task.T_world_start if what == "start" else task.T_world_goal
            assert np.linalg.norm(T_obj[:3, 3] - target[:3, 3]) < 1e-3
            assert not scene.checker.in_collision(q)


@pytest.mark.parametrize("name", PAPER_TASKS + ("insert_nut_lower_right",))
def test_demonstrated_path_is_reachable_continuously(client, rng, name):
    task = get_task(name)
    scene = build_scene(task, client, with_robot=True)
    _, T_ref = noiseless_path(json.loads(demo_truth_path(name).read_text()))
    T_world = task.T_world_ref @ T_ref[::4]  # 30 Hz along the demonstration
    starts = start_goal_configurations(scene, rng, n_solutions=4)["start"]
    rep = track_path_from_any(scene, T_world, starts, rng)
    assert rep.all_ok, f"{name}: pose {rep.worst_index} of {len(T_world)} has no IK solution near its neighbour's"
    assert rep.max_step_rad <= 0.35
