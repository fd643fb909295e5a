import numpy as np
import pytest

from pipeline.learning.demonstration import load_demonstration
from pipeline.learning.demonstration import AlignConfig
from tasks import build_scene, get_task
from tasks.clearance import _min_span, _nearest_gaps, _slide, _spans, pose_gap_m, tightest_clearance


@pytest.fixture(scope="module")
def nut_scene():
    import pybullet as pb

    task = get_task("remove_nut")
    demo = load_demonstration(task, acfg=AlignConfig(n_poses=80))
    c = pb.connect(pb.DIRECT)
    yield build_scene(task, c), np.einsum("ij,njk->nik", task.T_world_ref, demo.T_ref_obj)
    pb.disconnect(c)


def test_the_nearest_gaps_are_those_of_the_full_cap_query(nut_scene):
    """Querying at a cheap cap first gives the same nearest poses, in the same order, with the same gaps."""
    scene, T_path = nut_scene
    full = np.array([pose_gap_m(scene, T, 0.04) for T in T_path])
    for n in (3, 12, 40, len(T_path)):
        cheap = _nearest_gaps(scene, T_path, 0.04, n)
        free_f, free_c = np.flatnonzero(full > 1e-5), np.flatnonzero(cheap > 1e-5)
        near_f = free_f[np.argsort(full[free_f], kind="stable")][:n]
        near_c = free_c[np.argsort(cheap[free_c], kind="stable")][:n]
        assert np.array_equal(near_f, near_c)
        assert np.array_equal(full[near_f], cheap[near_c])
        assert np.all(cheap <= full + 1e-12)  # elsewhere a lower bound


def test_a_slide_with_a_growing_query_cap_ends_where_the_full_cap_slide_does(nut_scene):
    scene, T_path = nut_scene
    T = T_path[len(T_path) // 2]
    for u in np.eye(3).tolist() + (-np.eye(3)).tolist():
        u = np.array(u)
        grown = _slide(scene, T, u, 0.04)
        fixed = _slide(scene, T, u, 0.04, first_cap_m=0.04)
        assert abs(grown - fixed) < 2e-5, (u, grown, fixed)


def test_the_shortest_span_stopping_slides_early_is_the_shortest_of_all_spans_exactly(nut_scene):
    """Slides stopped once they outrun the shortest span so far give the same shortest span, to the bit, with
    fewer distance queries, on poses in the passage and in the open."""
    scene, T_path = nut_scene
    calls = {"n": 0}
    query = scene.object_clearance_pq

    def counted(p, q, cap):
        calls["n"] += 1
        return query(p, q, cap)

    scene.object_clearance_pq = counted
    try:
        saved = 0
        for T in T_path[:: len(T_path) // 8]:
            axes = np.concatenate([scene.task.T_world_ref[:3, :3].T, T[:3, :3].T])
            calls["n"] = 0
            every = _spans(scene, T, axes, 0.04).min()
            n_every = calls["n"]
            calls["n"] = 0
            assert _min_span(scene, T, axes, 0.04) == every
            saved += n_every - calls["n"]
        assert saved > 0
    finally:
        del scene.object_clearance_pq


def test_the_clearance_of_the_nut_is_its_radial_gap(nut_scene):
    scene, T_path = nut_scene
    T_ref = np.einsum("ij,njk->nik", np.linalg.inv(scene.task.T_world_ref), T_path)
    est = tightest_clearance(scene, T_ref)
    assert 0.0006 < est.clearance_m < 0.001  # the 0.95 mm radial gap, the demonstration tilting a little
