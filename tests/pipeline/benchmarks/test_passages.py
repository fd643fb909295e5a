"""The passages are real: most small perturbations of the object in its passage collide."""
import numpy as np
import pytest

from mocap_io.transforms import translation
from tasks import TASK_NAMES, build_scene, get_task
from tasks.generators import generator_clearance_m, passage_exit
from pipeline.benchmarks.passages import PASSAGE_CHECKS, perturbation_collision_rate


@pytest.mark.parametrize("name,max_t,max_r,rate", PASSAGE_CHECKS)
def test_passage_is_narrow(client, rng, name, max_t, max_r, rate):
    task = get_task(name)
    scene = build_scene(task, client)
    r = perturbation_collision_rate(scene, task.T_world_start, max_t, max_r, rng)
    assert r > rate, f"{name}: only {r:.0%} of perturbations collide"


@pytest.mark.parametrize("name", TASK_NAMES)
def test_start_and_goal_are_free_and_the_passage_has_its_clearance(client, name):
    task = get_task(name)
    passage = passage_exit(task)
    scene = build_scene(task, client)
    assert not scene.object_in_collision(task.T_world_start)
    assert not scene.object_in_collision(task.T_world_goal)
    seated = task.T_ref_start if not passage.is_free(task.T_ref_start) else task.T_ref_goal
    assert not passage.is_free(seated)
    # sideways by less than the clearance: free; by a little more: collides
    side = np.zeros(3)
    side[(passage.axis + 1) % 3] = 1.0
    if task.moving.name == "cup":  # the tightest gap is the 1 mm above the shelf board
        side = np.array([0.0, 0.0, -1.0])
    c = generator_clearance_m(task)
    T = lambda d: task.T_world_ref @ translation(d * side) @ seated  # noqa: E731
    assert not scene.object_in_collision(T(0.7 * c))
    assert scene.object_in_collision(T(c + 0.0005))


@pytest.mark.parametrize("name", ["remove_nut", "unhang_tire", "retrieve_cup"])
def test_object_becomes_free_at_the_passage_exit(client, name):
    task = get_task(name)
    passage = passage_exit(task)
    scene = build_scene(task, client)
    ax, v, side = passage.axis, passage.value_m, passage.free_side
    lateral = np.zeros(3)
    lateral[(ax + 1) % 3] = 0.004  # well beyond the clearance
    if task.moving.name == "cup":
        lateral = np.array([0.0, 0.0, 0.02])  # a lift beyond the 15 mm under the top board

    def at(coord):
        T = task.T_ref_start.copy()
        T[ax, 3] = coord
        return task.T_world_ref @ translation(lateral) @ T

    assert scene.object_in_collision(at(v - side * 0.004))  # still engaged: the sideways shift collides
    assert not scene.object_in_collision(at(v + side * 0.004))  # past the exit: free
