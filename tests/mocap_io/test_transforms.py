import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap_io.transforms import (R_ZUP_FROM_YUP, inv_pose, matrix_to_quat, matrix_to_rotvec, matrix_to_rpy,
                                 pose_from_pq, pq_from_pose, quat_continuous, quat_to_matrix, rotvec_to_matrix,
                                 rpy_to_matrix)


def random_poses(rng, n):
    R = Rotation.random(n, random_state=rng.integers(1 << 31)).as_matrix()
    T = np.repeat(np.eye(4)[None], n, axis=0)
    T[:, :3, :3] = R
    T[:, :3, 3] = rng.normal(size=(n, 3))
    return T


def test_quaternion_round_trip_is_scalar_last_and_sign_normalised(rng):
    T = random_poses(rng, 200)
    p, q = pq_from_pose(T)
    assert np.all(q[:, 3] >= 0)
    assert np.allclose(pose_from_pq(p, q), T, atol=1e-12)
    assert np.allclose(pose_from_pq(p, -q), T, atol=1e-12)  # q and -q are the same rotation
    # scalar-last like PyBullet / scipy: the identity is (0, 0, 0, 1)
    assert np.allclose(matrix_to_quat(np.eye(3)), [0, 0, 0, 1])
    assert np.allclose(quat_to_matrix(np.array([0, 0, np.sin(0.5), np.cos(0.5)])), Rotation.from_euler("z", 1.0).as_matrix())


def test_inverse_and_rpy_convention(rng):
    T = random_poses(rng, 50)
    assert np.allclose(np.einsum("nij,njk->nik", T, inv_pose(T)), np.eye(4), atol=1e-12)
    rpy = np.array([0.3, -0.2, 1.1])
    R = rpy_to_matrix(rpy)
    Rx = Rotation.from_euler("x", 0.3).as_matrix()
    Ry = Rotation.from_euler("y", -0.2).as_matrix()
    Rz = Rotation.from_euler("z", 1.1).as_matrix()
    assert np.allclose(R, Rz @ Ry @ Rx)
    assert np.allclose(matrix_to_rpy(R), rpy)
    assert np.allclose(rotvec_to_matrix(matrix_to_rotvec(R)), R)


def test_y_up_to_z_up_is_a_proper_rotation_mapping_up_to_up():
    R = R_ZUP_FROM_YUP
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(R @ [1, 0, 0], [1, 0, 0])


def test_quat_continuity_skips_gaps():
    q = np.array([[0, 0, 0, 1.0], [np.nan] * 4, [0, 0, 0, -1.0], [0, 0, 0.1, -0.995]])
    valid = np.all(np.isfinite(q), axis=1)
    out = quat_continuous(q, valid)
    assert out[2, 3] > 0 and out[3, 3] > 0
    assert np.all(np.isnan(out[1]))


@pytest.mark.parametrize("bad", [np.zeros(4)])
def test_zero_quaternion_is_rejected(bad):
    with pytest.raises(ValueError):
        quat_to_matrix(bad)


def test_single_item_fast_paths_agree_with_scipy(rng):
    Rs = Rotation.random(300, random_state=7).as_matrix()
    # include rotations near 0 and near pi, where the closed forms need care
    extra = [np.eye(3), Rotation.from_rotvec([0, 0, np.pi - 1e-5]).as_matrix(),
             Rotation.from_rotvec([1e-9, 0, 0]).as_matrix(), Rotation.from_rotvec(np.array([1, 1, 0]) / 2 ** 0.5 * np.pi).as_matrix()]
    for R in list(Rs) + extra:
        q = matrix_to_quat(R)
        qs = Rotation.from_matrix(R).as_quat()
        assert abs(abs(np.dot(q, qs)) - 1) < 1e-12 and q[3] >= 0
        assert np.allclose(quat_to_matrix(q), R, atol=1e-12)
        rv = matrix_to_rotvec(R)
        assert np.allclose(rotvec_to_matrix(rv), R, atol=1e-9)
        assert np.linalg.norm(rv) <= np.pi + 1e-9
    # batches and single items give the same answers
    assert np.allclose(matrix_to_quat(Rs)[5], matrix_to_quat(Rs[5]))
    assert np.allclose(matrix_to_rotvec(Rs)[5], matrix_to_rotvec(Rs[5]))


def test_rpy_fast_path_matches_scipy_and_round_trips():
    for rpy in np.random.default_rng(1).uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], (200, 3)):
        R = rpy_to_matrix(rpy)
        assert np.allclose(R, Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-12)
        assert np.allclose(rpy_to_matrix(matrix_to_rpy(R)), R, atol=1e-9)
    Rl = rpy_to_matrix(np.array([0.3, np.pi / 2, 0.5]))  # gimbal lock: roll reported as 0, same rotation
    assert np.allclose(rpy_to_matrix(matrix_to_rpy(Rl)), Rl, atol=1e-9)


def test_batch_paths_match_scipy():
    R = Rotation.random(500, random_state=3).as_matrix()
    q = matrix_to_quat(R)
    qs = Rotation.from_matrix(R).as_quat()
    assert np.allclose(np.abs(np.sum(q * qs, axis=1)), 1.0) and np.all(q[:, 3] >= 0)
    rv = Rotation.random(500, random_state=4).as_rotvec()
    rv[0] = 0.0
    rv[1] = [1e-13, 0, 0]
    assert np.allclose(rotvec_to_matrix(rv), Rotation.from_rotvec(rv).as_matrix(), atol=1e-12)


def test_batch_rpy_matches_the_single_path_including_gimbal_lock():
    R = Rotation.random(300, random_state=9).as_matrix()
    R[0] = rpy_to_matrix(np.array([0.3, np.pi / 2, 0.5]))
    R[1] = rpy_to_matrix(np.array([-0.2, -np.pi / 2, 1.1]))
    batch = matrix_to_rpy(R)
    assert np.allclose(batch, np.array([matrix_to_rpy(r) for r in R]), atol=1e-12)
    assert np.allclose(rpy_to_matrix(batch), R, atol=1e-9)


def test_the_pose_module_loads_without_the_readers():
    """Worker processes import ``mocap_io.transforms`` only; pandas and polars (0.6 s) stay out."""
    import subprocess
    import sys

    code = ("import sys, mocap_io.transforms; "
            "print(sorted(m for m in ('pandas', 'polars', 'pyarrow', 'mocap_io._table') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr
