"""Motive CSV writer and reader: round trips and a real export."""
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import mocap_io
from mocap_io import MocapFormatError, RigidBodyTrack, Take, TakeMetadata, read_motive, write_motive

DATA = Path(__file__).resolve().parents[1] / "data"


def _take(seed: int, n_bodies: int, n_frames: int, gap_prob: float, names) -> Take:
    rng = np.random.default_rng(seed)
    frames = np.arange(n_frames) + int(rng.integers(0, 1000))
    t = frames / 120.0
    bodies = {}
    for k in range(n_bodies):
        valid = rng.random(n_frames) > gap_prob
        P = np.where(valid[:, None], rng.uniform(-3, 3, (n_frames, 3)), np.nan)
        Q = np.where(valid[:, None], Rotation.random(n_frames, random_state=seed + k).as_quat(), np.nan)
        E = np.where(valid, rng.uniform(0, 1e-3, n_frames), np.nan)
        bodies[names[k]] = RigidBodyTrack(names[k], frames, t, P, Q, valid, E, body_id=str(k + 1))
    return Take(bodies=bodies, metadata=TakeMetadata(format="motive", capture_rate_hz=120.0, export_rate_hz=120.0))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 10_000), n_bodies=st.integers(1, 3), n_frames=st.integers(1, 40),
       gap=st.sampled_from([0.0, 0.2, 0.6]), version=st.sampled_from(["1.21", "1.22", "1.23", "1.24"]),
       units=st.sampled_from(["m", "cm", "mm"]), up=st.sampled_from(["y", "z"]),
       rot=st.sampled_from(["Quaternion", "XYZ", "ZYX", "YZX"]))
def test_write_then_read_round_trip(tmp_path, seed, n_bodies, n_frames, gap, version, units, up, rot):
    names = ["hub", "lug nut, M12", 'cup "blue"'][:n_bodies]  # commas and quotes are quoted
    take = _take(seed, n_bodies, n_frames, gap, names)
    path = write_motive(take, tmp_path / f"t{seed}.csv", version=version, units=units, up=up, rotation_type=rot)
    back = read_motive(path, up=up)
    assert back.metadata.version == version and back.metadata.units == units
    assert back.metadata.rotation_type == rot
    assert back.body_names == names
    res = {"m": 1e-6, "cm": 1e-8, "mm": 1e-9}[units]  # 6 decimals in the file's unit
    for name in names:
        a, b = take.body(name), back.body(name)
        assert np.array_equal(a.frames, b.frames)
        assert np.allclose(a.times_s, b.times_s, atol=1e-9)  # absolute time = frame / rate
        assert np.array_equal(a.valid, b.valid)
        v = a.valid
        assert np.allclose(a.positions_m[v], b.positions_m[v], atol=2 * res)
        dots = np.abs(np.sum(a.quaternions_xyzw[v] * b.quaternions_xyzw[v], axis=1))
        assert np.all(dots > 1 - (1e-9 if rot == "Quaternion" else 1e-8))  # Euler: 1e-6 deg in the file
        assert np.all(np.isnan(b.positions_m[~v]))


def test_y_up_file_is_rotated_not_swapped(tmp_path):
    take = _take(3, 1, 5, 0.0, ["b"])
    p = write_motive(take, tmp_path / "y.csv", up="y")
    raw = read_motive(p, up="z")  # read without the conversion: the file's own Y-up numbers
    conv = read_motive(p, up="y")
    P = raw.body("b").positions_m
    assert np.allclose(conv.body("b").positions_m, np.c_[P[:, 0], -P[:, 2], P[:, 1]], atol=1e-6)
    assert np.allclose(conv.body("b").positions_m, take.body("b").positions_m, atol=2e-6)


def test_real_motive_1_23_export():
    """tests/data: a real Motive 1.23 export (MIT, see tests/data/LICENSES.md); values checked by hand
    against row 8 of the file: Rotation X,Y,Z,W = -0.008570,-0.649345,-0.001615,-0.760444 and
    Position X,Y,Z = 3.717927,0.045963,-2.209530 (metres, Y-up)."""
    take = mocap_io.read(DATA / "motive_v1.23_1rigidbody_rbmarkers_quality_meanerror_quat_m_120Hz_crlf__parse_optitrack_csv.csv")
    md = take.metadata
    assert (md.version, md.units, md.export_rate_hz) == ("1.23", "m", 120.0)
    b = take.body("ernesto_body")
    assert len(b.times_s) == 499 and b.frames[0] == 0 and np.isclose(b.times_s[1], 1 / 120)
    # Y-up (x, y, z) -> Z-up (x, -z, y)
    assert np.allclose(b.positions_m[0], [3.717927, 2.209530, 0.045963], atol=1e-9)
    q_file = np.array([-0.008570, -0.649345, -0.001615, -0.760444])
    R_file = Rotation.from_quat(q_file).as_matrix()
    R_expect = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]]) @ R_file
    assert np.allclose(Rotation.from_quat(b.quaternions_xyzw[0]).as_matrix(), R_expect, atol=1e-5)
    assert np.isclose(b.mean_marker_error_m[0], 0.000727)
    assert len(take.markers) == 8  # 4 rigid-body markers and 4 labeled markers


def test_bad_input_is_one_line_naming_the_file(tmp_path):
    p = tmp_path / "not_mocap.csv"
    p.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(MocapFormatError) as e:
        mocap_io.read(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)
    good = write_motive(_take(1, 1, 5, 0.0, ["b"]), tmp_path / "g.csv")
    lines = good.read_text().splitlines()
    lines[9] = lines[9].replace(lines[9].split(",")[3], "abc", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(MocapFormatError, match=r"row 10: non-numeric cell 'abc'"):
        read_motive(bad)
    short = tmp_path / "short.csv"
    short.write_text("\n".join(lines[:9] + [",".join(lines[8].split(",")[:4])]) + "\n")
    with pytest.raises(MocapFormatError, match="header promises"):
        read_motive(short)


def _lines(tmp_path, n=12, seed=5):
    return write_motive(_take(seed, 1, n, 0.0, ["b"]), tmp_path / "src.csv").read_text().splitlines()


def test_bom_lf_and_crlf_read_the_same(tmp_path):
    lines = _lines(tmp_path)
    a = tmp_path / "crlf.csv"
    a.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    b = tmp_path / "bom_lf.csv"
    b.write_bytes(b"\xef\xbb\xbf" + ("\n".join(lines) + "\n").encode())
    ta, tb = read_motive(a), read_motive(b)
    assert np.array_equal(ta.body("b").positions_m, tb.body("b").positions_m)


def test_time_is_frame_over_export_rate_with_jumping_frames_and_rounded_time_column(tmp_path):
    lines = _lines(tmp_path)
    head, rows = lines[:7], lines[7:]
    out = []
    for k, r in enumerate(rows):
        c = r.split(",")
        frame = 5000 + k + (10 if k > 5 else 0)  # starts anywhere, jumps by 10
        c[0], c[1] = str(frame), f"{round(frame / 120.0, 3):.3f}"  # Time rounded to ms
        out.append(",".join(c))
    p = tmp_path / "jump.csv"
    p.write_text("\n".join(head + out) + "\n")
    b = read_motive(p).body("b")
    assert b.frames[0] == 5000 and b.frames[6] == 5016
    assert np.allclose(b.times_s, b.frames / 120.0, atol=1e-12)  # absolute, not re-zeroed, not the rounded column


def test_frozen_repeated_poses_are_reported_and_optionally_occluded(tmp_path):
    lines = _lines(tmp_path, 12)
    frozen = lines[9].split(",")
    for k in (10, 11, 12, 13):  # four more frames repeat frame 2's pose exactly
        c = lines[k].split(",")
        lines[k] = ",".join(c[:2] + frozen[2:])
    p = tmp_path / "frozen.csv"
    p.write_text("\n".join(lines) + "\n")
    t = read_motive(p)
    assert t.metadata.frozen_runs == (("b", int(frozen[0]), 5),)
    assert t.body("b").valid[2:7].all()
    t2 = read_motive(p, frozen_as_occluded=True)
    v = t2.body("b").valid
    assert v[2] and not v[3:7].any() and v[7]
