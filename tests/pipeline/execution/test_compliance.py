"""The admittance of the held object: it gives way sideways to contact, keeps its progress along the motion,
stays bounded, and its joint offsets move the object's origin by the offset."""
import numpy as np
import pytest

from pipeline.execution.compliance import Admittance, ComplianceConfig

DT = 1.0 / 240


def test_a_force_along_the_motion_is_ignored_and_a_sideways_one_gives_way():
    adm = Admittance(ComplianceConfig())
    v = np.array([0.0, 0.0, 0.05])  # moving along z
    for _ in range(10):
        adm.update(np.array([0.0, 0.0, -80.0]), np.zeros(3), v, DT)  # pushed back along the passage
    assert not adm.active
    for _ in range(10):
        adm.update(np.array([30.0, 0.0, -80.0]), np.zeros(3), v, DT)
    dx, dy, dz = adm.offset[:3]
    assert dx > 0 and dy == 0 and dz == pytest.approx(0.0, abs=1e-15)
    assert dx == pytest.approx(10 * DT * 30.0 * ComplianceConfig().admittance_m_per_n_s)


def test_the_last_direction_of_motion_is_kept_when_the_arm_stops():
    adm = Admittance(ComplianceConfig())
    adm.update(np.zeros(3), np.zeros(3), np.array([0.05, 0.0, 0.0]), DT)
    adm.update(np.array([-50.0, 0.0, 0.0]), np.zeros(3), np.zeros(3), DT)  # at rest, pushed back along x
    assert not adm.active


def test_the_offset_is_bounded_in_rate_and_size_and_small_forces_are_ignored():
    cfg = ComplianceConfig()
    adm = Admittance(cfg)
    adm.update(np.array([0.0, 0.5 * cfg.deadband_n, 0.0]), np.zeros(3), np.array([0.0, 0.0, 0.1]), DT)
    assert not adm.active
    adm.update(np.array([0.0, 1e6, 0.0]), np.array([1e6, 0.0, 0.0]), np.array([0.0, 0.0, 0.1]), DT)
    assert adm.offset[1] == pytest.approx(cfg.max_rate_m_s * DT)
    assert adm.offset[3] == pytest.approx(cfg.max_rate_rad_s * DT)
    for _ in range(2000):
        adm.update(np.array([0.0, 1e6, 0.0]), np.array([1e6, 0.0, 0.0]), np.array([0.0, 0.0, 0.1]), DT)
    assert np.linalg.norm(adm.offset[:3]) == pytest.approx(cfg.max_offset_m)
    assert np.linalg.norm(adm.offset[3:]) == pytest.approx(cfg.max_offset_rad)
    assert adm.max_offset_m == pytest.approx(cfg.max_offset_m)


def test_disabled_compliance_never_moves():
    adm = Admittance(ComplianceConfig(enabled=False))
    adm.update(np.array([0.0, 100.0, 0.0]), np.ones(3), np.array([0.0, 0.0, 0.1]), DT)
    assert not adm.active


def test_joint_offsets_move_the_object_by_the_offset():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7))
    adm = Admittance(ComplianceConfig())
    adm.offset[:] = [0.001, -0.0005, 0.0002, 0.004, 0.0, -0.002]
    dq = adm.joint_offset(J)
    assert np.allclose(J @ dq, adm.offset, atol=1e-7)  # damped: off by lambda^2 / sigma^2 of the offset
    assert np.linalg.norm(dq) <= np.linalg.norm(np.linalg.pinv(J) @ adm.offset) + 1e-12  # the least-norm one


def test_no_spin_about_the_direction_of_motion():
    """A nut pushed along its stud: the moment about the stud (friction on the bore's flats) must not spin
    it; a moment across the stud tilts it to follow the stud."""
    adm = Admittance(ComplianceConfig())
    v = np.array([0.0, 0.0, 0.05])
    adm.update(np.array([0.0, 10.0, 0.0]), np.array([0.0, 0.0, 2.0]), v, DT)
    assert adm.offset[5] == 0.0 and adm.offset[1] > 0
    adm.update(np.array([0.0, 10.0, 0.0]), np.array([1.0, 0.0, 2.0]), v, DT)
    assert adm.offset[3] > 0 and adm.offset[5] == 0.0
