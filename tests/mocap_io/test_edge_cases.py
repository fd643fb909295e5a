"""One test per class of bad or unusual input found by fuzzing real exports: every input ends in a correct
take (exit 0) or one error line naming the file and row (exit 2) with no output file; nothing in between."""
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from mocap_io import RigidBodyTrack, Take, TakeMetadata, read, write_motive
from mocap_io.__main__ import main

DATA = Path(__file__).resolve().parents[1] / "data"
F = {p.name.split("__")[0]: p for p in DATA.glob("*.csv")}
ROS1 = F["ros1_rostopic_echo_p_format_vicon_TransformStamped"]
ROS2 = F["ros2_topic_echo_csv_format_vicon_TransformStamped"]
M123 = F["motive_v1.23_1rigidbody_rbmarkers_quality_meanerror_quat_m_120Hz_crlf"]


def cli(capsys, *args):
    """Run ``python -m mocap_io`` in this process: (exit code, stdout, stderr lines)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning is a failure, not a line before the error
        code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, [line for line in err.splitlines() if line.strip()]


def assert_bad(capsys, tmp_path, path, *args, match):
    out = tmp_path / "out.csv"
    code, _, err = cli(capsys, "convert", path, "--out", out, *args)
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("error: ") and str(path) in err[0], err
    assert match in err[0], err
    assert "np.float64" not in err[0] and "Traceback" not in err[0]
    assert not out.exists() and not list(out.parent.glob(".out.csv.*"))
    return err[0]


def lines(path):
    return Path(path).read_text().splitlines()


def with_cell(src, row: int, col: int, value: str) -> list[str]:
    """The lines of ``src`` with cell ``col`` of line ``row`` (0-based, comma-separated) replaced."""
    text = lines(src)
    cells = text[row].split(",")
    cells[col] = value
    text[row] = ",".join(cells)
    return text


def write(tmp_path, name, text_lines, newline="\n"):
    p = tmp_path / name
    p.write_text(newline.join(text_lines) + newline)
    return p


def qtm(names, rows, head=None):
    per_body = "X\tY\tZ\tRoll\tPitch\tYaw\tResidual\t" + "\t".join(f"Rot[{k}]" for k in range(9))
    header = head or "Frame\tTime\t" + "\t".join([per_body] * len(names))
    return (["NO_OF_FRAMES\t%d" % len(rows), "NO_OF_CAMERAS\t8", f"NO_OF_BODIES\t{len(names)}", "FREQUENCY\t100",
             "DATA_INCLUDED\t6D", "BODY_NAMES\t" + "\t".join(names), header] + rows)


def qtm_row(frame, time, xyz=(100.0, 200.0, 300.0), n=1):
    body = "\t".join(str(v) for v in xyz) + "\t0\t0\t0\t0.5\t1\t0\t0\t0\t1\t0\t0\t0\t1"
    return f"{frame}\t{time}\t" + "\t".join([body] * n)


# --- units on formats whose unit is fixed --------------------------------------------------------------


@pytest.mark.parametrize("path", [ROS1, ROS2])
def test_ros_with_units_mm_is_exit_2_not_a_traceback(capsys, tmp_path, path):
    assert_bad(capsys, tmp_path, path, "--units", "mm", match="--units mm does not apply: ROS messages are in metres")
    assert cli(capsys, "convert", path, "--out", tmp_path / "ok.csv", "--units", "m")[0] == 0


def test_tum_with_units_mm_is_refused_not_scaled(capsys, tmp_path):
    p = write(tmp_path, "traj.txt", ["1.0 0.1 0.2 0.3 0 0 0 1", "1.1 0.2 0.2 0.3 0 0 0 1"])
    assert_bad(capsys, tmp_path, p, "--units", "mm", match="--units mm does not apply: TUM trajectories are in metres")


def test_qualisys_positions_are_millimetres_only(capsys, tmp_path):
    p = write(tmp_path, "t_6D.tsv", qtm(["cup"], [qtm_row(1, "0.000"), qtm_row(2, "0.010")]))
    assert_bad(capsys, tmp_path, p, "--units", "m", match="--units m does not apply")
    assert read(p, units="mm").body("cup").positions_m[0][0] == pytest.approx(0.1)


# --- quotes, blanks, huge numbers -----------------------------------------------------------------------


def _big_motive(tmp_path, n=3000) -> Path:
    rng = np.random.default_rng(0)
    frames = np.arange(n)
    P = rng.uniform(-1, 1, (n, 3))
    Q = Rotation.random(n, random_state=1).as_quat()
    tr = RigidBodyTrack("nut", frames, frames / 120.0, P, Q, np.ones(n, bool), np.full(n, 1e-4), body_id="1")
    take = Take(bodies={"nut": tr}, metadata=TakeMetadata(format="motive", capture_rate_hz=120.0,
                                                          export_rate_hz=120.0))
    return write_motive(take, tmp_path / "big.csv", units="mm")


def test_stray_quote_in_a_big_file_names_its_row(capsys, tmp_path):
    p = _big_motive(tmp_path)
    assert p.stat().st_size > 128_000
    text = lines(p)
    cells = text[2000].split(",")
    cells[4] = '"' + cells[4]
    text[2000] = ",".join(cells)
    p.write_text("\r\n".join(text) + "\r\n")
    err = assert_bad(capsys, tmp_path, p, match="non-numeric cell")
    assert "row 2001" in err


def test_motive_huge_frame_number_is_out_of_range(capsys, tmp_path):
    text = lines(M123)
    text[7] = "1e19" + text[7][text[7].index(","):]
    p = write(tmp_path, "m.csv", text)
    assert "row 8" in assert_bad(capsys, tmp_path, p, match="value 1e+19 in column 1 (Frame) is out of range")


def test_motive_fractional_frame_is_named_without_numpy_repr(capsys, tmp_path):
    text = lines(M123)
    text[9] = "12.5" + text[9][text[9].index(","):]
    p = write(tmp_path, "m.csv", text)
    assert_bad(capsys, tmp_path, p, match="frame number 12.5 is not an integer")


def test_absurd_magnitudes_are_refused(capsys, tmp_path):
    p = write(tmp_path, "m.csv", with_cell(M123, 10, 6, "1e305"))
    assert "row 11" in assert_bad(capsys, tmp_path, p, match="out of range")
    p = write(tmp_path, "m.csv", with_cell(M123, 10, 6, "5e8"))  # parses, but 500,000 km from the origin
    assert "row 11" in assert_bad(capsys, tmp_path, p, match="out of range (at most 1e+06 m)")


def test_ros1_stamp_too_large_for_a_float(capsys, tmp_path):
    p = write(tmp_path, "r.csv", with_cell(ROS1, 3, 2, "9" * 400))
    assert "row 4" in assert_bad(capsys, tmp_path, p, match="header.stamp")


def test_ros1_blank_stamp_is_an_error_not_a_nan_time(capsys, tmp_path):
    p = write(tmp_path, "r.csv", with_cell(ROS1, 5, 2, ""))
    assert "row 6" in assert_bad(capsys, tmp_path, p, match="blank header.stamp")


def test_ros1_unset_stamps_fall_back_to_receive_time(tmp_path):
    text = lines(ROS1)
    out = [text[0]]
    for line in text[1:]:
        cells = line.split(",")
        cells[2] = "0"
        out.append(",".join(cells))
    p = write(tmp_path, "r.csv", out)
    t = read(p)
    b = t.body("vicon/t265_tracker/t265_tracker")
    assert "every header.stamp is 0" in t.metadata.notes[0]
    assert b.times_s[0] == pytest.approx(int(text[1].split(",")[0]) * 1e-9, abs=1e-6)


def test_qtm_blank_frame_cell_is_one_line_no_warning(capsys, tmp_path):
    p = write(tmp_path, "t_6D.tsv", qtm(["cup"], [qtm_row(1, "0.000"), qtm_row("", "0.010"), qtm_row(3, "0.020")]))
    assert "row 9" in assert_bad(capsys, tmp_path, p, match="missing frame number")


def test_tum_all_equal_timestamps(capsys, tmp_path):
    p = write(tmp_path, "traj.txt", ["1.0 0.1 0.2 0.3 0 0 0 1", "1.0 0.2 0.2 0.3 0 0 0 1", "1.0 0.3 0.2 0.3 0 0 0 1"])
    assert "row 2" in assert_bad(capsys, tmp_path, p, match="appears twice with different values")
    same = write(tmp_path, "same.txt", ["1.0 0.1 0.2 0.3 0 0 0 1"] * 3)
    code, _, err = cli(capsys, "convert", same, "--out", tmp_path / "s.csv")
    assert code == 0 and len(err) == 1 and "dropped 2 repeated rows" in err[0]
    assert len(lines(tmp_path / "s.csv")) == 2


# --- names and descriptor rows --------------------------------------------------------------------------


def test_qtm_duplicate_names_keep_both_bodies(capsys, tmp_path):
    p = write(tmp_path, "t_6D.tsv", qtm(["cup", "cup"], [qtm_row(1, "0.000", n=2), qtm_row(2, "0.010", n=2)]))
    code, _, err = cli(capsys, "convert", p, "--out", tmp_path / "o.csv")
    assert code == 0 and any("two rigid bodies are named 'cup'" in e for e in err)
    assert read(p).body_names == ["cup", "cup (2)"]


def test_vicon_duplicate_segment_names_keep_both(tmp_path):
    p = write(tmp_path, "v.csv", ["Segments", "100", ",,S:Body,,,,,,S:Body,,,,,",
                                  "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ,RX,RY,RZ,TX,TY,TZ",
                                  ",,deg,deg,deg,mm,mm,mm,deg,deg,deg,mm,mm,mm",
                                  "1,0,0,0,0,1,2,3,0,0,0,4,5,6", "2,0,0,0,0,1,2,3,0,0,0,4,5,6"])
    t = read(p)
    assert t.body_names == ["S:Body", "S:Body (2)"]
    assert np.allclose(t.body("S:Body (2)").positions_m[0], [0.004, 0.005, 0.006])
    assert any("two rigid bodies are named" in w for w in t.metadata.warnings)


def test_vicon_units_row_in_radians(tmp_path):
    rv = np.array([0.1, -0.2, 0.3])
    p = write(tmp_path, "v.csv", ["Segments", "100", ",,S:Body,,,,,", "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ",
                                  ",,rad,rad,rad,mm,mm,mm", f"1,0,{rv[0]},{rv[1]},{rv[2]},1,2,3"])
    q = read(p).body("S:Body").quaternions_xyzw[0]
    assert np.allclose(Rotation.from_quat(q).as_rotvec(), rv)


def test_vicon_segments_with_no_data_rows(capsys, tmp_path):
    p = write(tmp_path, "v.csv", ["Segments", "100", ",,S:Body,,,,,", "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ",
                                  ",,deg,deg,deg,mm,mm,mm"])
    assert_bad(capsys, tmp_path, p, match="no data rows in section Segments")


def _swap_rows(text, a, b):
    text = list(text)
    text[a], text[b] = text[b], text[a]
    return text


def test_motive_descriptor_rows_are_read_by_label(tmp_path):
    swapped = write(tmp_path, "s.csv", _swap_rows(lines(M123), 3, 4))  # ID row above the Name row
    assert read(swapped).body_names == ["ernesto_body"]
    assert np.array_equal(read(swapped).body("ernesto_body").positions_m, read(M123).body("ernesto_body").positions_m,
                          equal_nan=True)


def test_motive_without_a_name_row_is_exit_2(capsys, tmp_path):
    text = lines(M123)
    p = write(tmp_path, "m.csv", text[:3] + text[4:])
    assert_bad(capsys, tmp_path, p, match="no descriptor row labelled 'Name'")
    twice = text[:4] + [text[3]] + text[4:]
    p = write(tmp_path, "m2.csv", twice)
    assert_bad(capsys, tmp_path, p, match="two descriptor rows are labelled 'Name'")


# --- times and frames -----------------------------------------------------------------------------------


def test_qualisys_times_come_from_its_time_column(tmp_path):
    p = write(tmp_path, "t_6D.tsv", qtm(["cup"], [qtm_row(1, "0.000"), qtm_row(2, "0.010"), qtm_row(3, "0.020")]))
    b = read(p).body("cup")
    assert np.allclose(b.times_s, [0.0, 0.01, 0.02], atol=1e-12)  # not Frame / FREQUENCY (0.01, 0.02, 0.03)


def test_time_column_that_departs_from_the_frames_is_reported(capsys, tmp_path):
    text = lines(M123)
    out = text[:7]
    for line in text[7:]:
        f, _, rest = line.split(",", 2)
        out.append(f"{f},{int(f) / 60:.6f},{rest}")  # the Time column says 60 Hz, the header 120 Hz
    p = write(tmp_path, "m.csv", out)
    code, stdout, _ = cli(capsys, "info", p)
    assert code == 0 and "departs from frame / rate" in stdout
    assert read(p).body("ernesto_body").times_s[1] == pytest.approx(1 / 60, abs=1e-6)


def test_info_flags_frame_jumps_and_summarises_frozen_runs(capsys, tmp_path):
    text = lines(M123)
    out = text[:7]
    for k, line in enumerate(text[7:]):
        f, t, rest = line.split(",", 2)
        shift = 32000 if k >= 200 else 0
        out.append(f"{int(f) + shift},{(int(f) + shift) / 120:.6f},{rest}")
    p = write(tmp_path, "m.csv", out)
    code, stdout, _ = cli(capsys, "info", p)
    assert code == 0 and "frame numbers jump 1 times (largest: by 32001 frames" in stdout
    frozen = [line for line in stdout.splitlines() if line.startswith("frozen")]
    assert len(frozen) <= 1


def test_repeated_frames_are_dropped_with_a_count_or_refused(capsys, tmp_path):
    text = lines(M123)
    p = write(tmp_path, "m.csv", text[:20] + [text[19], text[19]] + text[20:])
    code, _, err = cli(capsys, "convert", p, "--out", tmp_path / "o.csv")
    assert code == 0 and len(err) == 1 and "dropped 2 repeated rows" in err[0] and "row 21" in err[0]
    assert len(lines(tmp_path / "o.csv")) == 1 + 499
    cells = text[19].split(",")
    cells[6] = "9.0"
    p = write(tmp_path, "m2.csv", text[:20] + [",".join(cells)] + text[20:])
    assert "row 21" in assert_bad(capsys, tmp_path, p, match="appears twice with different values")
    p = write(tmp_path, "m3.csv", text[:20] + [text[10]] + text[20:])
    assert "row 21" in assert_bad(capsys, tmp_path, p, match="rows must be in time order")


# --- zero rows, 3D-only, messages -----------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["motive", "qualisys", "ros1", "tum"])
def test_zero_data_rows_is_exit_2_in_every_format(capsys, tmp_path, kind):
    if kind == "motive":
        p = write(tmp_path, "m.csv", lines(M123)[:7])
    elif kind == "qualisys":
        p = write(tmp_path, "t_6D.tsv", qtm(["cup"], []))
    elif kind == "ros1":
        p = write(tmp_path, "r.csv", lines(ROS1)[:1])
    else:
        p = write(tmp_path, "t.txt", ["# timestamp tx ty tz qx qy qz qw"])
        assert_bad(capsys, tmp_path, p, "--format", "tum", match="no data rows")
        return
    assert_bad(capsys, tmp_path, p, match="no data rows")


def test_qualisys_3d_export_names_no_invented_body(capsys, tmp_path):
    p = write(tmp_path, "t_3D.tsv", ["NO_OF_FRAMES\t1", "FREQUENCY\t100", "DATA_INCLUDED\t3D",
                                     "MARKER_NAMES\tm1\tm2", "Frame\tTime\tm1 X\tm1 Y\tm1 Z", "1\t0.0\t1\t2\t3"])
    err = assert_bad(capsys, tmp_path, p, match="no rigid body")
    assert "body1" not in err
    assert any("export 6D data" in n for n in read(p).metadata.notes)


def test_units_hint_uses_the_command_line_spelling(capsys, tmp_path):
    err = assert_bad(capsys, tmp_path, F["motive_v1.22_2rigidbodies_euler_noRotType_mm_60of240Hz_markers"],
                     match="pass --units m, cm or mm")
    assert "units='m'" not in err


def test_canonical_output_round_trips_the_take(tmp_path):
    take = read(M123)
    out = tmp_path / "o.csv"
    assert main(["convert", str(M123), "--out", str(out)]) == 0
    table = pd.read_csv(out)
    b = take.body("ernesto_body")
    assert list(table.columns) == ["time", "body", "x", "y", "z", "qx", "qy", "qz", "qw"]
    assert np.allclose(table.time, b.times_s, atol=1e-9)
    v = b.valid
    assert np.allclose(table[["x", "y", "z"]].to_numpy()[v], b.positions_m[v], atol=1e-9)
    assert table[~v][["x", "qw"]].isna().all().all()


def test_a_row_of_blank_cells_only_is_no_data(capsys, tmp_path):
    """Every parsed value NaN (the range check must not look for a culprit that is not there)."""
    text = lines(F["motive_v1.23_EMPTY_no_assets_360Hz_huLocaleTime"])[:7] + [","]
    p = write(tmp_path, "m.csv", text)
    code, out, err = cli(capsys, "info", p)
    assert code == 2 and len(err) == 1 and "no data rows" in err[0]
    take_text = lines(M123)[:7] + [",,,,,,,,,,"]
    p = write(tmp_path, "m2.csv", take_text)
    assert_bad(capsys, tmp_path, p, match="no data rows")
