"""Where the pose constraint holds: the scope's names and the tilt limit's box."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.core.pose_scope import PoseScope, as_pose_scope, tilt_tsr


def test_the_scope_names_and_a_clear_error_for_others():
    assert as_pose_scope("passage") is PoseScope.PASSAGE and as_pose_scope(PoseScope.OFF) is PoseScope.OFF
    with pytest.raises(ValueError, match=r"--pose-constraint: 'loose' is not one of task, passage, off"):
        as_pose_scope("loose", "--pose-constraint")


@pytest.mark.parametrize("limit_deg", [3.0, 10.0, 30.0])
def test_the_tilt_box_lies_inside_the_cone_and_reaches_it(limit_deg):
    """Every rotation in the box tilts the z axis at most ``limit_deg`` (any yaw, random and at the corners),
    and the corners reach the cone: the box is the largest of its shape."""
    t = tilt_tsr(limit_deg)
    a = t.Bw[3, 1]
    rng = np.random.default_rng(0)
    rpy = np.c_[rng.uniform(-a, a, (500, 2)), rng.uniform(-np.pi, np.pi, 500)]
    corners = np.array([[sr * a, sp * a, y] for sr in (-1, 1) for sp in (-1, 1) for y in (-3.0, 0.0, 2.0)])
    for r in np.r_[rpy, corners]:
        R = Rotation.from_euler("xyz", r).as_matrix()
        T = np.eye(4)
        T[:3, :3] = R
        assert t.contains(T, 1e-9)
        assert np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))) <= limit_deg + 1e-9
    # the corners reach the cone but for the margin; a pose the planner's tolerance (1e-3) lets out keeps it
    R = Rotation.from_euler("xyz", [a + 0.002, a + 0.002, 0.7]).as_matrix()
    assert np.degrees(np.arccos(R[2, 2])) == pytest.approx(limit_deg, abs=1e-9)
    R = Rotation.from_euler("xyz", [a + 0.001, a + 0.001, -2.0]).as_matrix()
    assert np.degrees(np.arccos(R[2, 2])) < limit_deg
    tipped = np.eye(4)
    tipped[:3, :3] = Rotation.from_euler("xyz", [a + 0.01, 0.0, 0.0]).as_matrix()
    assert not t.contains(tipped, 1e-6)
    with pytest.raises(ValueError, match="tilt_limit_deg"):
        tilt_tsr(95.0)
