"""Random Volume Descent and its box widths (pipeline.learning.pose_constraint)."""
import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io.transforms import matrix_to_rpy
from pipeline.learning.pose_constraint import RVDConfig, arc_widths, euler_box_volumes, random_volume_descent, rpy_box_widths


def _widths_one_by_one(F, R):
    out = []
    for f in F:
        e = matrix_to_rpy(np.einsum("ji,njk->nik", f, R))
        out.append([arc_widths(e[None, :, 0])[0], np.ptp(e[:, 1]), arc_widths(e[None, :, 2])[0]])
    return np.array(out)


def test_box_widths_equal_those_of_matrix_to_rpy_including_the_pitch_singularity():
    """The widths from the five entries the angles read are those of matrix_to_rpy on each frame's
    rotations, also where a frame puts a rotation at pitch +-pi/2 (matrix_to_rpy's roll = 0 there)."""
    rng = np.random.default_rng(2)
    R = Rotation.random(random_state=3).as_matrix() @ Rotation.from_rotvec(rng.normal(0, 0.5, (50, 3))).as_matrix()
    F = Rotation.random(9, random_state=4).as_matrix()
    F[0] = R[7] @ Rotation.from_euler("y", np.pi / 2).as_matrix().T  # R[7] at pitch +pi/2 in this frame
    F[1] = R[3] @ Rotation.from_euler("xyz", [0.3, -np.pi / 2, 0.2]).as_matrix().T
    assert abs(matrix_to_rpy(F[0].T @ R[7])[1] - np.pi / 2) < 1e-7
    got = rpy_box_widths(F, R)
    assert np.allclose(got, _widths_one_by_one(F, R), rtol=0, atol=1e-12)


def test_evaluating_the_first_candidates_first_changes_nothing():
    """RVD looks at the first ``lead`` candidates of a chunk before the rest: the same frame, volume and
    number of tries whatever ``lead``, the same rng state after."""
    R = Rotation.random(random_state=5).as_matrix() @ Rotation.from_rotvec(
        np.random.default_rng(6).normal(0, 0.3, (40, 3))).as_matrix()
    out = []
    for lead in (1, 8, 32):
        rng = np.random.default_rng(7)
        Rf, v, tries = random_volume_descent(lambda F: euler_box_volumes(F, R), rng, RVDConfig(max_failures=200),
                                             lead=lead)
        out.append((Rf, v, tries, rng.random()))
    for Rf, v, tries, nxt in out[1:]:
        assert np.array_equal(Rf, out[0][0]) and v == out[0][1] and tries == out[0][2] and nxt == out[0][3]
    assert out[0][2] > 200  # it improved before it stopped
