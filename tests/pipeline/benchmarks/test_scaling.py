"""The scaling study's generated nut variants: task files that load, with the clearance they are named for."""
import numpy as np
import pybullet as pb
import pytest

from pipeline.benchmarks.scaling import nut_variant
from tasks import build_scene, resolve_task
from tasks.clearance import pose_gap_m


@pytest.mark.parametrize("clearance_mm", [0.5, 4.0])
def test_a_nut_variant_has_its_clearance_around_the_stud_and_at_the_start(tmp_path, clearance_mm):
    task = resolve_task(str(nut_variant(tmp_path, clearance_mm)))
    assert task.name == f"remove_nut_{clearance_mm:g}mm".replace(".", "p") and task.demo is not None
    c = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, c)
        scene.set_object_pose(task.T_world_start)
        cps = pb.getClosestPoints(scene.moving, scene.reference, 0.05, physicsClientId=c)
        assert min(p[8] for p in cps) == pytest.approx(clearance_mm / 1000, abs=2e-5)
        # 15 mm further out along the stud, away from the hub's face, only the stud is near: the gap is the
        # radial clearance (a polygonal bore around a polygonal stud: within a tenth of a millimetre)
        T = task.T_world_start.copy()
        T[:3, 3] += task.T_world_ref[:3, 2] * 0.015
        assert pose_gap_m(scene, T, cap_m=0.02) == pytest.approx(clearance_mm / 1000, abs=1e-4)
    finally:
        pb.disconnect(c)
    assert (tmp_path / task.name / "demo.csv").stat().st_size > 10_000


def test_obstacle_variants_add_posts_that_keep_clear_of_the_planned_sweep(tmp_path):
    from pipeline.benchmarks.scaling import obstacle_variants

    files = obstacle_variants(tmp_path, counts=(0, 3))
    t0, t3 = resolve_task(str(files[0])), resolve_task(str(files[3]))
    assert len(t3.obstacles) == len(t0.obstacles) + 3
    posts = [o for o in t3.obstacles if o.name.startswith("post")]
    xy = np.array([o.T_world_body[:2, 3] for o in posts])
    assert min(np.linalg.norm(a - b) for i, a in enumerate(xy) for b in xy[i + 1:]) >= 0.09  # 4 cm posts, 5 cm apart
    c = pb.connect(pb.DIRECT)
    try:  # the nut at its start and goal is well clear of every post
        scene = build_scene(t3, c)
        for T in (t3.T_world_start, t3.T_world_goal):
            scene.set_object_pose(T)
            for b, o in zip(scene.obstacles, t3.obstacles):
                if o.name.startswith("post"):
                    assert not pb.getClosestPoints(scene.moving, b, 0.05, physicsClientId=c)
    finally:
        pb.disconnect(c)
