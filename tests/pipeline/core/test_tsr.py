import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.tsr import TSR, TSRSet, angle_interval_displacement, tsr_from_dict, tsr_to_dict

T0 = make_pose(Rotation.from_euler("xyz", [0.3, -0.4, 1.2]).as_matrix(), [0.5, -0.2, 0.8])
TE = make_pose(Rotation.from_euler("xyz", [-0.7, 0.2, 0.1]).as_matrix(), [0.01, 0.02, -0.03])


def pose_in(t: TSR, xyz, rpy):
    """The world pose whose TSR coordinates are (xyz, rpy)."""
    return t.T0_w @ make_pose(rpy_to_matrix(np.array(rpy, dtype=float)), np.array(xyz, dtype=float)) @ t.Tw_e


def test_angle_interval_displacement_wraps():
    assert angle_interval_displacement(np.pi, 3.0, np.pi + 0.2) == 0.0
    assert angle_interval_displacement(-np.pi + 0.1, 3.0, np.pi + 0.2) == 0.0  # the same angle, wrapped
    assert np.isclose(angle_interval_displacement(0.5, -0.2, 0.2), 0.3)
    assert np.isclose(angle_interval_displacement(-0.5, -0.2, 0.2), -0.3)
    assert np.isclose(angle_interval_displacement(3.2, -0.2, 0.2), -(2 * np.pi - 0.2 - 3.2))  # closer to lo across pi
    assert angle_interval_displacement(12.0, -np.inf, np.inf) == 0.0


@pytest.mark.parametrize("roll", [np.pi, -np.pi, np.pi - 1e-9])
def test_roll_and_yaw_at_plus_minus_pi_with_non_identity_frames(roll):
    B = np.array([[-0.01, 0.01]] * 3 + [[np.pi - 0.1, np.pi + 0.1], [-0.1, 0.1], [np.pi - 0.1, np.pi + 0.1]])
    t = TSR(T0, TE, B)
    assert t.contains(pose_in(t, [0, 0, 0], [roll, 0.0, -np.pi]))
    assert t.contains(pose_in(t, [0.01, -0.01, 0], [roll, 0.05, np.pi]))
    out = pose_in(t, [0, 0, 0.03], [roll, 0, np.pi])
    assert np.isclose(t.distance(out), 0.02)


def test_equivalent_rpy_triple_closest_to_the_bounds_is_used():
    # (r, p, y) and (r + pi, pi - p, y + pi) are the same rotation; bounds around the second form
    t = TSR(np.eye(4), np.eye(4), np.array([[-1, 1]] * 3 + [[3.0, 3.3], [-0.1, 0.1], [3.0, 3.3]]))
    R = rpy_to_matrix(np.array([3.1, 0.05, 3.2]))
    # scipy extracts the form near (-0.04, 3.09, 0.06): the displacement must still be zero
    assert t.distance(make_pose(R)) < 1e-9


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_pitch_singularity(pitch):
    s = 1.0 if pitch > 0 else -1.0
    # at pitch = +-pi/2 only yaw - s*roll is defined: check it numerically
    R1 = rpy_to_matrix(np.array([0.3, pitch, 0.5]))
    R2 = rpy_to_matrix(np.array([0.3 + 0.2, pitch, 0.5 + s * 0.2]))
    assert np.allclose(R1, R2)
    # bounds that only contain the pose for a roll the extraction would not pick
    B = np.array([[-1, 1]] * 3 + [[1.0, 1.2], [pitch - 0.01, pitch + 0.01], [-4, 4]])
    t = TSR(T0, TE, B)
    T = pose_in(t, [0, 0, 0], [1.1, pitch, 0.2 + s * 1.1])
    assert t.distance(T) < 1e-6


def test_contains_is_distance_within_tol_on_random_poses(rng):
    B = np.array([[-0.05, 0.05], [-0.02, 0.1], [0, 0.3], [-0.5, 0.5], [-0.3, 0.2], [2.5, 3.5]])
    t = TSR(T0, TE, B)
    inside = 0
    for _ in range(400):
        R = Rotation.from_rotvec(rng.normal(0, 0.6, 3)).as_matrix()
        T = T0 @ make_pose(R @ rpy_to_matrix(np.array([0, 0, 3.0])), rng.normal(0.05, 0.1, 3)) @ TE
        for tol in (1e-6, 0.05, 0.3):
            assert t.contains(T, tol) == (t.distance(T) <= tol)
        inside += t.contains(T, 0.3)
    assert 0 < inside < 400
    for _ in range(200):  # samples are inside
        assert t.distance(t.sample(rng)) < 1e-9


def test_distance_is_exact_for_known_offsets():
    B = np.array([[-0.01, 0.01]] * 3 + [[-0.1, 0.1]] * 3)
    t = TSR(T0, TE, B)
    T = pose_in(t, [0.03, 0, 0], [0, 0, 0.25])
    assert np.allclose(t.displacement(T), [0.02, 0, 0, 0, 0, 0.15])


def test_full_turn_is_unbounded_and_set_distance_is_the_minimum(rng):
    t = TSR(np.eye(4), np.eye(4), np.array([[0, 0]] * 3 + [[-4.0, 4.0], [0, 0], [0, 0]]))
    assert np.all(np.isinf(t.Bw[3]))
    a = TSR(np.eye(4), np.eye(4), np.array([[0, 0.1]] + [[0, 0]] * 5))
    b = TSR(make_pose(None, [1, 0, 0]), np.eye(4), np.array([[0, 0.1]] + [[0, 0]] * 5))
    s = TSRSet((a, b))
    T = make_pose(None, [0.6, 0, 0])
    assert np.isclose(s.distance(T), 0.4) and np.isclose(a.distance(T), 0.5)
    assert s.contains(make_pose(None, [1.05, 0, 0]))


def test_json_round_trip_with_infinities():
    t = TSR(T0, TE, np.array([[-np.inf, np.inf]] * 3 + [[-0.1, 0.2], [-np.inf, np.inf], [0.0, 0.3]]))
    d = json.loads(json.dumps(tsr_to_dict(t)))
    assert d["Bw"][0] == [None, None]
    u = tsr_from_dict(d)
    assert np.array_equal(u.Bw, t.Bw) and np.allclose(u.T0_w, t.T0_w) and np.allclose(u.Tw_e, t.Tw_e)
    s = TSRSet((t, u))
    back = TSRSet(tuple(tsr_from_dict(json.loads(json.dumps(tsr_to_dict(m)))) for m in s.members))
    assert np.array_equal(back.members[1].Bw, t.Bw)
    with pytest.raises(ValueError, match="6x2"):
        TSR(np.eye(4), np.eye(4), np.zeros((5, 2)))


@pytest.mark.parametrize("pitch_box", [(-0.3, 0.2), (1.2, np.pi / 2), (-np.pi / 2, -1.4), (-np.inf, np.inf)])
def test_contains_rotations_agrees_with_contains_many(rng, pitch_box):
    """The rotation-only test of a translation-free TSR (the pose constraint) equals the full test, with a
    pitch box inside (-pi/2, pi/2) (where the alternative RPY triple is skipped) and touching the
    singularity (where it is not)."""
    B = np.array([[-np.inf, np.inf]] * 3 + [[-0.5, 0.5], list(pitch_box), [2.5, 3.5]])
    t = TSR(T0, TE, B)
    centre = 0.5 * (pitch_box[0] + pitch_box[1]) if np.isfinite(pitch_box[0]) else 0.0
    R = rpy_to_matrix(np.array([0, centre, 3.0])) @ Rotation.from_rotvec(rng.normal(0, 0.5, (3000, 3))).as_matrix()
    # poses inside only through the alternative triple (roll + pi, pi - pitch, yaw + pi), within 0.3
    alt_only = [rpy_to_matrix(np.array([np.pi + r, np.pi / 2 - 0.1, 3.0 - np.pi])) for r in (-0.2, 0.0, 0.3)]
    R = np.concatenate([R, alt_only])
    T = np.repeat(np.eye(4)[None], len(R), axis=0)
    T[:, :3, :3] = R
    T[:, :3, 3] = rng.normal(0, 5, (len(R), 3))  # any translation: unbounded
    Tw = T0 @ T @ TE  # TSR coordinates T -> world poses
    Rw = Tw[:, :3, :3]
    for tol in (1e-9, 0.05, 0.3):
        a = t.contains_rotations(Rw, tol)
        assert np.array_equal(a, t.contains_many(Tw, tol))
        assert np.array_equal(a, [t.contains(T_, tol) for T_ in Tw])
        L = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
        assert np.array_equal(t.contains_rotations(L.T @ Rw, tol, left=L), a)
        assert 0 < a.sum() < len(a)
    if pitch_box[1] == np.pi / 2:
        assert t.contains_rotations(Rw[-3:], 0.3).all()
    with pytest.raises(ValueError, match="unbounded translation"):
        TSR(T0, TE, np.r_[np.zeros((3, 2)), B[3:]]).contains_rotations(Rw)


@pytest.mark.parametrize("pitch_box", [(-0.3, 0.2), (1.2, np.pi / 2), (-np.inf, np.inf)])
@pytest.mark.parametrize("frames", ["identity", "rotated"])
def test_contains_axis_angle_agrees_with_contains_rotations(rng, pitch_box, frames):
    """Exploration's test on axis-angle draws (no matrices where the principal rpy triple decides) equals
    the matrix test, with the left factor, roll and yaw boxes across +-pi, and identity or rotated TSR
    frames (the third row / first column shortcut must carry both)."""
    T0_, TE_ = (np.eye(4), np.eye(4)) if frames == "identity" else (T0, TE)
    for yaw in ([2.5, 3.5], [-np.inf, np.inf]):
        B = np.array([[-np.inf, np.inf]] * 3 + [[-0.5, 0.5], list(pitch_box), yaw])
        t = TSR(T0_, TE_, B)
        centre = 0.5 * (pitch_box[0] + pitch_box[1]) if np.isfinite(pitch_box[0]) else 0.0
        C = T0_[:3, :3] @ rpy_to_matrix(np.array([0.2, centre, 3.0])) @ TE_[:3, :3]  # inside, in the world
        L = Rotation.from_rotvec([0.3, -0.2, 0.5]).as_matrix()
        u = rng.normal(size=(4000, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        ang = rng.uniform(0.0, 0.9, 4000)
        R = Rotation.from_rotvec(u * ang[:, None]).as_matrix()
        for tol in (1e-9, 0.05):
            a = t.contains_axis_angle(u, ang, tol, left=L.T @ C)
            assert np.array_equal(a, t.contains_rotations(R, tol, left=L.T @ C))
            assert 0 < a.sum() < len(a)
    with pytest.raises(ValueError, match="unbounded translation"):
        TSR(T0, TE, np.r_[np.zeros((3, 2)), B[3:]]).contains_axis_angle(u, ang)


def test_extended_to_holds_the_pose_across_the_wrap_and_in_a_turned_frame():
    from mocap_io.transforms import make_pose, rpy_to_matrix
    T0 = make_pose(rpy_to_matrix(np.array([0.3, -0.2, 2.9])), [0.1, 0.2, 0.3])
    B = np.array([[-0.01, 0.01], [-0.01, 0.01], [0, 0.05], [-0.1, 0.1], [-0.1, 0.1], [3.0, 3.1]])  # yaw at +pi
    t = TSR(T0, np.eye(4), B)
    rng = np.random.default_rng(0)
    for _ in range(200):
        T = T0 @ make_pose(rpy_to_matrix(rng.uniform([-0.5, -1.2, -np.pi], [0.5, 1.2, np.pi])),
                           rng.uniform(-0.05, 0.05, 3))
        e = t.extended_to(T)
        assert e.contains(T)
        assert np.all(e.Bw[:, 0] <= t.Bw[:, 0]) and np.all(e.Bw[:, 1] >= t.Bw[:, 1])  # only ever wider
    inside = T0 @ make_pose(np.eye(3), [0.0, 0.0, 0.02]) @ make_pose(rpy_to_matrix(np.array([0, 0, 3.05])))
    assert t.extended_to(inside) is t
    # just past yaw = +pi (stored as -pi + 0.05): the yaw bound grows by 0.09 rad upwards, not by 2 pi down
    past = T0 @ make_pose(rpy_to_matrix(np.array([0.0, 0.0, -np.pi + 0.05])))
    e = t.extended_to(past)
    assert np.isclose(e.Bw[5, 1], np.pi + 0.05 + 1e-3) and e.Bw[5, 0] == 3.0
