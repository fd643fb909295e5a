"""The scaling study's generated nut variants: task files that load, with the clearance they are named for."""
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
