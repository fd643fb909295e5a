"""Every real export in tests/data imports correctly; values checked by hand against the raw rows."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

import mocap_io
from mocap_io import MocapFormatError, detect_format, read

DATA = Path(__file__).resolve().parents[1] / "data"
F = {p.name.split("__")[0]: p for p in DATA.glob("*.csv")}
YUP = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])  # Y-up -> Z-up: (x, y, z) -> (x, -z, y)


def test_detects_each_format_from_content():
    assert detect_format(F["motive_v1.21_1rigidbody_quat_m_120Hz_rbmarkers_unlabeled"]) == "motive"
    assert detect_format(F["vicon_nexus_trajectories_markers_mm_100Hz"]) == "vicon"
    assert detect_format(F["ros1_rostopic_echo_p_format_t265_Odometry"]) == "ros1"
    assert detect_format(F["ros2_topic_echo_csv_format_vicon_TransformStamped"]) == "ros2"


def test_motive_1_21_two_blank_label_cells_quaternion_metres():
    t = read(F["motive_v1.21_1rigidbody_quat_m_120Hz_rbmarkers_unlabeled"])
    b = t.body("Rigid Body 1")
    assert (t.metadata.version, t.metadata.units, len(b.times_s)) == ("1.21", "m", 250)
    # row 8: rotation 0.000035,0.000016,-0.000030,-1.000000 (w = -1: identity), position 0.060002,0.019150,0.076611
    assert np.allclose(b.positions_m[0], YUP @ [0.060002, 0.019150, 0.076611], atol=1e-9)
    # identity in the Y-up world: in our Z-up world the body's orientation is the frame change itself
    assert np.allclose(Rotation.from_quat(b.quaternions_xyzw[0]).as_matrix(), YUP, atol=1e-4)
    assert np.isclose(b.mean_marker_error_m[0], 0.000004)  # 'Error Per Marker'


def test_motive_1_22_euler_without_rotation_type_needs_units():
    p = F["motive_v1.22_2rigidbodies_euler_noRotType_mm_60of240Hz_markers"]
    with pytest.raises(MocapFormatError, match="no .Length Units. key: pass --units m, cm or mm"):
        read(p)
    t = read(p, units="mm")
    md = t.metadata
    assert (md.capture_rate_hz, md.export_rate_hz, md.rotation_type) == (240.0, 60.0, "XYZ")
    assert t.body_names == ["RigidBody 01", "RigidBody 02"]
    b = t.body("RigidBody 01")
    assert len(b.times_s) == 227 and np.isclose(b.times_s[1] - b.times_s[0], 1 / 60)
    # row 8: X,Y,Z angles -5.911591, 29.923708, 2.317891 deg; position -10.650912, 155.687256, -27.749178 mm
    R_file = Rotation.from_euler("XYZ", [-5.911591, 29.923708, 2.317891], degrees=True).as_matrix()
    assert np.allclose(Rotation.from_quat(b.quaternions_xyzw[0]).as_matrix(), YUP @ R_file, atol=1e-6)
    assert np.allclose(b.positions_m[0], YUP @ np.array([-10.650912, 155.687256, -27.749178]) / 1000, atol=1e-9)
    guessed = read(p, units="auto")
    assert guessed.metadata.units == "mm" and guessed.metadata.units_source.startswith("heuristic")


def test_motive_1_23_markers_only_and_empty_take():
    t = read(F["motive_v1.23_unlabeled_markers_only_mm_360Hz_msTime"])
    assert t.bodies == {} and "no rigid body in the file" in t.metadata.notes
    assert np.allclose(t.markers["Unlabeled 1036"][0], YUP @ np.array([2659.741943, -830.793884, -2862.191650]) / 1000)
    # the Time column is rounded to ms (0.003); time is frame / export rate
    e = read(F["motive_v1.23_EMPTY_no_assets_360Hz_huLocaleTime"])
    assert e.bodies == {} and e.markers == {} and "no rigid body in the file" in e.metadata.notes
    assert e.metadata.capture_start_time.endswith("DU.")  # Hungarian PM designator, kept verbatim


def test_motive_1_24_timecode_column_and_centimetres():
    t = read(F["motive_v1.24_markers_only_cm_120Hz_timecode"])
    assert t.metadata.version == "1.24" and t.metadata.units == "cm"
    m = t.markers["Oak-D-Kamera:Marker 001"]
    assert np.allclose(m[0], YUP @ np.array([-92.003639, 311.561951, 134.137253]) / 100)


def test_vicon_trajectories():
    t = read(F["vicon_nexus_trajectories_markers_mm_100Hz"])
    assert t.metadata.format == "vicon" and len(t.markers) == 51 and t.bodies == {}
    assert np.allclose(t.markers["boite:gauche_ext"][0], [0.0441628, -0.276862, 0.675697])  # Z-up, mm -> m


def test_vicon_segments_are_helical_axis_degrees(tmp_path):
    rv = np.array([10.0, -20.0, 30.0])
    lines = ["Segments", "100", ",,Tool:Body,,,,,", "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ", ",,deg,deg,deg,mm,mm,mm",
             f"1,0,{rv[0]},{rv[1]},{rv[2]},100,200,300", "2,0,,,,,,", ""]
    p = tmp_path / "seg.csv"
    p.write_text("\n".join(lines))
    b = read(p).body("Tool:Body")
    assert np.allclose(Rotation.from_quat(b.quaternions_xyzw[0]).as_rotvec(), np.radians(rv))
    assert np.allclose(b.positions_m[0], [0.1, 0.2, 0.3]) and not b.valid[1]


def test_ros1_prefers_header_stamp_and_ros2_agrees():
    r1 = read(F["ros1_rostopic_echo_p_format_vicon_TransformStamped"])
    r2 = read(F["ros2_topic_echo_csv_format_vicon_TransformStamped"])
    b1, b2 = r1.body("vicon/t265_tracker/t265_tracker"), r2.body("vicon/t265_tracker/t265_tracker")
    assert np.isclose(b1.times_s[0], 1594684035.5738238, atol=1e-6)  # header.stamp, not %time (+295 ms)
    assert np.allclose(b1.positions_m[0], [-1.0275484874791208, 1.356312360541053, 0.8057809045368314])
    q = np.array([0.04762464788887069, -0.13051192100447118, 0.9088026864576558, -0.39341607551869495])
    assert abs(abs(np.dot(b1.quaternions_xyzw[0], q)) - 1) < 1e-9
    n = min(len(b1.times_s), len(b2.times_s))
    assert np.allclose(b1.times_s[:n], b2.times_s[:n], atol=1e-6)
    assert np.allclose(b1.positions_m[:n], b2.positions_m[:n])
    receive = mocap_io.read_ros1(F["ros1_rostopic_echo_p_format_vicon_TransformStamped"], use_receive_time=True)
    lag = receive.body("vicon/t265_tracker/t265_tracker").times_s[0] - b1.times_s[0]
    assert 0.28 < lag < 0.31


def test_ros1_odometry():
    b = read(F["ros1_rostopic_echo_p_format_t265_Odometry"]).body("camera_pose_frame")
    assert len(b.times_s) == 228
    assert np.isclose(b.times_s[0], 1594684035.859086752, atol=1e-6)
    assert np.allclose(b.positions_m[0], [-0.05797789245843887, -0.03468429297208786, 0.015345878899097443])


QTM = """NO_OF_FRAMES\t3
NO_OF_CAMERAS\t8
NO_OF_BODIES\t2
FREQUENCY\t100
NO_OF_ANALOG\t0
ANALOG_FREQUENCY\t0
DESCRIPTION\t--
TIME_STAMP\t2024-05-01, 10:00:00.000\t1234.5
DATA_INCLUDED\t6D
BODY_NAMES\tcup\tshelf
Frame\tTime\tX\tY\tZ\tRoll\tPitch\tYaw\tResidual\tRot[0]\tRot[1]\tRot[2]\tRot[3]\tRot[4]\tRot[5]\tRot[6]\tRot[7]\tRot[8]\tX\tY\tZ\tRoll\tPitch\tYaw\tResidual\tRot[0]\tRot[1]\tRot[2]\tRot[3]\tRot[4]\tRot[5]\tRot[6]\tRot[7]\tRot[8]
1\t0.000\t100.0\t200.0\t300.0\t0\t0\t90\t0.5\t0\t1\t0\t-1\t0\t0\t0\t0\t1\t0\t0\t0\t0\t0\t0\t0.2\t1\t0\t0\t0\t1\t0\t0\t0\t1
2\t0.010\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\tNaN\t0\t0\t0\t0\t0\t0\t0.2\t1\t0\t0\t0\t1\t0\t0\t0\t1
3\t0.020\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0\t0.2\t1\t0\t0\t0\t1\t0\t0\t0\t1
"""


def test_qualisys_6d_rot_is_column_major(tmp_path):
    p = tmp_path / "take_6D.tsv"
    p.write_text(QTM)
    assert detect_format(p) == "qualisys"
    t = read(p)
    cup = t.body("cup")
    assert t.body_names == ["cup", "shelf"] and t.metadata.units == "mm"
    assert np.allclose(cup.positions_m[0], [0.1, 0.2, 0.3])
    # Rot[0..2] = first column (0, 1, 0): a +90 deg yaw (row-major reading would give -90)
    assert np.isclose(Rotation.from_quat(cup.quaternions_xyzw[0]).as_euler("xyz", degrees=True)[2], 90.0)
    assert list(cup.valid) == [True, False, False]  # NaN and all-zero rows are occlusions
    assert np.isclose(cup.mean_marker_error_m[0], 0.0005)


def test_tum(tmp_path):
    p = tmp_path / "traj.txt"
    p.write_text("# timestamp tx ty tz qx qy qz qw\n1.0 0.1 0.2 0.3 0 0 0 1\n1.1 0.2 0.2 0.3 0 0 0.7071068 0.7071068\n")
    assert detect_format(p) == "tum"
    b = read(p).body("traj")
    assert np.allclose(b.times_s, [1.0, 1.1]) and np.allclose(b.positions_m[1], [0.2, 0.2, 0.3])


@pytest.mark.parametrize("content,problem", [
    ("hello world\nthis is not mocap\n", "unknown mocap format"),
    ("Format Version,1.23,Take Name,x\n\n,Type,Rigid Body\n", "truncated header"),
    ("", "empty file"),
])
def test_bad_files_raise_the_format_error(tmp_path, content, problem):
    p = tmp_path / "bad.csv"
    p.write_text(content)
    with pytest.raises(MocapFormatError, match=problem) as e:
        read(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mocap_io", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def test_cli_convert_writes_the_canonical_csv(tmp_path):
    out = tmp_path / "poses.csv"
    r = _cli("convert", F["motive_v1.22_2rigidbodies_euler_noRotType_mm_60of240Hz_markers"], "--out", out,
             "--units", "mm")
    assert r.returncode == 0, r.stderr
    lines = out.read_text().splitlines()
    assert lines[0] == "time,body,x,y,z,qx,qy,qz,qw"
    assert len(lines) == 1 + 2 * 227
    assert lines[1].startswith("0.0,RigidBody 01,") and lines[2].startswith("0.0,RigidBody 02,")
    table = pd.read_csv(out)
    take = read(F["motive_v1.22_2rigidbodies_euler_noRotType_mm_60of240Hz_markers"], units="mm")
    b = take.body("RigidBody 02")
    rows = table[table.body == "RigidBody 02"]
    assert np.allclose(rows.time, b.times_s, atol=1e-9)
    assert np.allclose(rows[["x", "y", "z"]].to_numpy(), b.positions_m, atol=1e-9)
    assert np.allclose(rows[["qx", "qy", "qz", "qw"]].to_numpy(), b.quaternions_xyzw, atol=1e-9)
    r = _cli("convert", F["motive_v1.21_1rigidbody_quat_m_120Hz_rbmarkers_unlabeled"], "--out", out,
             "--body", "Rigid Body 1")
    assert r.returncode == 0 and len(out.read_text().splitlines()) == 251


def test_cli_info(tmp_path):
    r = _cli("info", F["motive_v1.23_1rigidbody_rbmarkers_quality_meanerror_quat_m_120Hz_crlf"])
    assert r.returncode == 0
    assert "motive 1.23" in r.stdout and "'ernesto_body': 499 frames" in r.stdout and "longest gap 1 frames" in r.stdout
    r = _cli("info", F["motive_v1.23_EMPTY_no_assets_360Hz_huLocaleTime"])
    assert r.returncode == 0 and "no rigid body" in r.stdout


@pytest.mark.parametrize("args,message", [
    (["--units", "mm", "--body", "nope"], "no rigid body named 'nope'"),
    ([], "no 'Length Units' key"),
])
def test_cli_bad_input_exit_2_and_no_output(tmp_path, args, message):
    out = tmp_path / "o.csv"
    r = _cli("convert", F["motive_v1.22_2rigidbodies_euler_noRotType_mm_60of240Hz_markers"], "--out", out, *args)
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


def test_cli_no_rigid_body_and_not_mocap(tmp_path):
    out = tmp_path / "o.csv"
    r = _cli("convert", F["vicon_nexus_trajectories_markers_mm_100Hz"], "--out", out)
    assert r.returncode == 2 and "no rigid body" in r.stderr and not out.exists()
    junk = tmp_path / "junk.csv"
    junk.write_text("1,2\n3,4\n")
    r = _cli("convert", junk, "--out", out)
    assert r.returncode == 2 and "unknown mocap format" in r.stderr and str(junk) in r.stderr



@pytest.mark.parametrize("name, claimed, data", [
    ("trial.c3d", "not a C3D file", bytes(range(256)) * 2),
    ("run.bag", "not a ROS 1 bag", b"time,x,y\n1,2,3\n"),
    ("run.MCAP", "not a ROS 2 bag (mcap)", b"\x89MCAX" + bytes(64)),
    ("run.db3", "not a ROS 2 bag (sqlite3)", b""),
])
def test_file_named_like_a_binary_format_that_is_not_it(tmp_path, name, claimed, data):
    f = tmp_path / name
    f.write_bytes(data)
    with pytest.raises(MocapFormatError, match=re.escape(claimed)) as e:
        detect_format(f)
    assert e.value.path == str(f)


def test_unknown_text_lists_the_binary_formats_too(tmp_path):
    f = tmp_path / "take.txt"
    f.write_text("hello\n")
    with pytest.raises(MocapFormatError, match="ROS 1 and ROS 2 bags; C3D"):
        detect_format(f)

def test_cli_help_is_for_newcomers():
    r = _cli("--help")
    assert r.returncode == 0 and "convert" in r.stdout and "time,body,x,y,z,qx,qy,qz,qw" in r.stdout
