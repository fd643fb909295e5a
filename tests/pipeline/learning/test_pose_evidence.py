"""Which bounds of a pose constraint the geometry needs: probes turned past each bound."""
import numpy as np

from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.tsr import TSR
from pipeline.learning.pose_evidence import narrow_mask, pose_evidence


def _demo(rng, n=60):
    """A peg whose roll, pitch and yaw vary by a few degrees, in a hole (x < 0) for its first half."""
    rpy = rng.uniform(-0.03, 0.03, (n, 3))
    x = np.linspace(-0.1, 0.1, n)
    return np.array([make_pose(rpy_to_matrix(r), [xi, 0.0, 0.0]) for r, xi in zip(rpy, x)]), rpy


def test_a_hole_needs_the_tilt_bounds_in_the_passage_and_nothing_needs_the_spin(rng):
    """In the hole, a tilt of its axis (roll, pitch) beyond 5 deg collides and a spin (yaw) never does; out
    of the hole nothing collides. The tilt bounds are the passage's, the spin's is the demonstrator's habit;
    a wall that also stops tilting outside the hole makes the tilt bounds the geometry's everywhere."""
    T, rpy = _demo(rng)
    lo, hi = rpy.min(axis=0), rpy.max(axis=0)
    B = np.array([[-np.inf, np.inf]] * 3 + list(zip(lo, hi)))
    pose = TSR(np.eye(4), np.eye(4), B)
    narrow = T[:, 0, 3] < 0

    def in_hole(Tq):
        return Tq[0, 3] < 0 and np.degrees(np.arccos(np.clip(Tq[2, 2], -1, 1))) > 5.0

    ev = {b.dim: b for b in pose_evidence(in_hole, T, pose, narrow)}
    assert ev["roll"].source == ev["pitch"].source == "passage" and ev["yaw"].source == "habit"
    assert ev["roll"].passage_infeasible_share == 1.0 and ev["roll"].outside_infeasible_share == 0.0
    assert ev["yaw"].passage_infeasible_share == 0.0
    assert np.isclose(ev["pitch"].width_deg, np.degrees(hi[1] - lo[1]))

    def tilt_wall(Tq):
        return np.degrees(np.arccos(np.clip(Tq[2, 2], -1, 1))) > 5.0

    ev = {b.dim: b for b in pose_evidence(tilt_wall, T, pose, narrow)}
    assert ev["roll"].source == "geometry" and ev["yaw"].source == "habit"
    # a demonstration with no passage counts every pose as the passage's
    ev = {b.dim: b for b in pose_evidence(tilt_wall, T, pose, np.zeros(len(T), dtype=bool))}
    assert ev["pitch"].source == "geometry" and ev["pitch"].outside_infeasible_share is None


def test_an_unbounded_constraint_has_no_evidence_and_the_mask_follows_the_guided_segments():
    free = TSR(np.eye(4), np.eye(4), np.array([[-np.inf, np.inf]] * 6))
    assert pose_evidence(lambda T: False, np.tile(np.eye(4), (5, 1, 1)), free, np.ones(5, bool)) == ()
    m = narrow_mask(10, [(0, 3), (7, 10)])
    assert m.tolist() == [True] * 3 + [False] * 4 + [True] * 3
