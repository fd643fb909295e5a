"""Three classes of input that crashed the readers, fixed for every format at once (:mod:`mocap_io._source`,
:mod:`mocap_io._table`): a lone CR line end inside an LF or CRLF file, a byte-order mark in front of the
first cell, and a line of separators alone as wide as it likes."""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mocap_io
from mocap_io import MocapFormatError

DATA = Path(__file__).resolve().parents[1] / "data"
READABLE = sorted(p for p in DATA.glob("*.csv") if "EMPTY" not in p.name)


def _same(a, b):
    assert a.body_names == b.body_names
    for n in a.body_names:
        x, y = a.body(n), b.body(n)
        assert np.array_equal(x.times_s, y.times_s) and np.array_equal(x.valid, y.valid)
        assert np.allclose(x.positions_m, y.positions_m, equal_nan=True, atol=0)
        assert np.allclose(x.quaternions_xyzw, y.quaternions_xyzw, equal_nan=True, atol=0)


def _read(path, **kw):
    try:
        return mocap_io.read(path, **kw)
    except MocapFormatError as e:
        return e


def _lines(raw: bytes) -> list[bytes]:
    return re.split(rb"(?<=\n)", raw)


@pytest.mark.parametrize("src", READABLE, ids=lambda p: p.name[:40])
@pytest.mark.parametrize("where", [1, 3, 8, -5])
def test_a_lone_cr_ends_a_line_like_any_other(src, where, tmp_path):
    """One line's end turned into a lone CR (the file otherwise LF or CRLF), in the header or the data."""
    lines = _lines(src.read_bytes())
    k = where % (len(lines) - 1)
    lines[k] = lines[k].rstrip(b"\r\n") + b"\r"
    f = tmp_path / src.name
    f.write_bytes(b"".join(lines))
    want, got = _read(src), _read(f)
    if isinstance(want, MocapFormatError):
        assert isinstance(got, MocapFormatError)
    else:
        _same(want, got)


@pytest.mark.parametrize("src", READABLE, ids=lambda p: p.name[:40])
def test_a_byte_order_mark_is_not_part_of_the_first_cell(src, tmp_path):
    f = tmp_path / src.name
    f.write_bytes(b"\xef\xbb\xbf" + src.read_bytes())
    want, got = _read(src), _read(f)
    if isinstance(want, MocapFormatError):
        assert isinstance(got, MocapFormatError) and str(got) == str(want).replace(str(src), str(f))
    else:
        _same(want, got)


def test_a_bom_in_front_of_a_tum_file(tmp_path):
    t = np.arange(5) * 0.01
    rows = "\n".join(f"{x:.3f} 0.1 0.2 0.3 0 0 0 1" for x in t)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a, b = tmp_path / "a" / "tool.txt", tmp_path / "b" / "tool.txt"  # TUM names its body after the file
    a.write_text(rows + "\n")
    b.write_bytes(b"\xef\xbb\xbf" + a.read_bytes())
    _same(mocap_io.read(a), mocap_io.read(b))


ROS = [p for p in READABLE if p.name.startswith(("ros1", "ros2"))]


@pytest.mark.parametrize("src", ROS, ids=lambda p: p.name[:30])
@pytest.mark.parametrize("width", [5_000, 100_000])
def test_a_line_of_separators_alone_is_blank_whatever_its_width(src, width, tmp_path):
    lines = _lines(src.read_bytes())
    f = tmp_path / src.name
    f.write_bytes(b"".join(lines[:10] + [b"," * width + b"\n"] + lines[10:]))
    _same(mocap_io.read(src), mocap_io.read(f))
    # after a row with a blank stamp: that row is the error, one line, exit 2
    cells = lines[9].split(b",")
    cells[2 if src.name.startswith("ros1") else 0] = b""
    lines[9] = b",".join(cells)
    f.write_bytes(b"".join(lines[:10] + [b"," * width + b"\n"] + lines[10:]))
    r = subprocess.run([sys.executable, "-m", "mocap_io", "convert", str(f), "--out", str(tmp_path / "o.csv")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "row 10" in r.stderr and not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("src", READABLE, ids=lambda p: p.name[:30])
def test_one_row_100000_cells_wide_is_read_or_refused_in_one_line(src, tmp_path):
    """Not blank (a number in its first cell): pandas read in chunks took the chunk without it as too narrow
    ("Too many columns specified") and typed a column two ways (a DtypeWarning); read in one chunk, the row is
    data or an error naming it."""
    lines = _lines(src.read_bytes())
    sep = b"\t" if b"\t" in lines[len(lines) // 2] else b","
    k = len(lines) // 2
    f = tmp_path / src.name
    f.write_bytes(b"".join(lines[:k] + [b"1" + sep * 100_000 + b"\n"] + lines[k:]))
    r = subprocess.run([sys.executable, "-W", "error", "-m", "mocap_io", "convert", str(f), "--out", str(tmp_path / "o.csv")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode in (0, 2) and "Traceback" not in r.stderr and "Warning" not in r.stderr, r.stderr[-500:]
    if r.returncode == 2:
        assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "o.csv").exists()
