"""Object-only checks of a task's scene (tasks.scene)."""
import numpy as np
import pytest

from mocap_io.transforms import pq_from_pose
from pipeline.learning.demonstration import load_demonstration
from tasks import build_scene, get_task
from tasks.scene import FREE_RUN_WHOLE_CHECK


@pytest.mark.parametrize("name, shift_m", [("hang_tire", 0.01), ("insert_nut", 0.0015)])
def test_checks_by_piece_group_answer_as_the_whole_object(client, name, shift_m):
    """The exploration's scenes check the object group by group and stop at the first hit: on poses around
    the demonstration, many of them in collision, the answer is the whole compound's, pose by pose. (Both
    scenes share one client: the checks are pair queries against each scene's own bodies.)"""
    task = get_task(name)
    demo = load_demonstration(task).T_ref_obj
    whole = build_scene(task, client)
    split = build_scene(task, client, split_object_checks=True)
    assert len(split.moving_parts) >= 2 and not whole.moving_parts
    rng = np.random.default_rng(0)
    answers, longest_free_run = [], 0
    for k in range(300):
        T = task.T_world_ref @ demo[rng.integers(len(demo) // 2, len(demo))]
        T[:3, 3] += rng.uniform(-shift_m, shift_m, 3)
        if k % 100 < 12:  # runs of free poses, which switch the split scene to whole-object checks
            T = task.T_world_ref @ demo[0]
        p, q = (v.tolist() for v in pq_from_pose(T))
        answers.append((whole.object_in_collision_pq(p, q), split.object_in_collision_pq(p, q)))
        longest_free_run = max(longest_free_run, split._free_run)
    a = np.array(answers)
    assert np.array_equal(a[:, 0], a[:, 1])
    assert 0.2 < a[:, 0].mean() < 0.9
    assert longest_free_run > FREE_RUN_WHOLE_CHECK  # both ways of checking were used
