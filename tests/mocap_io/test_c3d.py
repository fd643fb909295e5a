"""C3D markers to rigid bodies (:mod:`mocap_io.c3d`): the C3D files are written here, with the c3d package, from the
committed Motive take of remove_nut and a marker template per body, with 0.3 mm of marker noise."""
import subprocess
import sys

import numpy as np
import pytest

import mocap_io
from mocap_io import MocapFormatError
from mocap_io.c3d import read_c3d, write_c3d
from scipy.spatial.transform import Rotation
from tasks import demo_path

NOISE_M = 0.0003
TEMPLATES = {"nut": np.array([[0.02, 0, 0], [0, 0.025, 0], [0, 0, 0.03], [-0.015, -0.01, 0.005]]),
             "hub": np.array([[0.1, 0, 0], [0, 0.12, 0], [0, 0, 0.08], [0.05, 0.05, 0.05], [-0.04, 0.03, 0.0]])}
SOURCE = {"nut": "lug_nut", "hub": "hub"}


@pytest.fixture(scope="module")
def take():
    return mocap_io.read(demo_path("remove_nut"))


def _markers(take, rng, prefix=True, noise=NOISE_M):
    out = {}
    for body, tmpl in TEMPLATES.items():
        T = take.body(SOURCE[body]).poses()
        for k, m in enumerate(tmpl):
            X = T[:, :3, :3] @ m + T[:, :3, 3] + rng.normal(0.0, noise, (len(T), 3))
            out[f"{body}:M{k + 1}" if prefix else f"{body}{k + 1}"] = X  # NaN where the body is occluded
    return out


def test_the_take_as_markers_gives_its_poses_within_the_marker_noise(take, tmp_path):
    f = write_c3d(_markers(take, np.random.default_rng(0)), tmp_path / "take.c3d", 120.0)
    got = mocap_io.read(f)
    assert got.metadata.format == "c3d" and got.body_names == ["nut", "hub"]
    for body in TEMPLATES:
        want, tr = take.body(SOURCE[body]), got.body(body)
        assert np.array_equal(want.valid, tr.valid) and np.allclose(want.times_s, tr.times_s)
        A, B = want.poses()[tr.valid], tr.poses()[tr.valid]
        # the template's frame is fixed in the rigid body: one pose X relates the two tracks (its mean here)
        Xs = np.einsum("nij,njk->nik", np.linalg.inv(A), B)
        X = np.eye(4)
        X[:3, :3] = Rotation.from_matrix(Xs[:, :3, :3]).mean().as_matrix()
        X[:3, 3] = Xs[:, :3, 3].mean(axis=0)
        E = np.einsum("nij,jk->nik", A, X)
        assert np.abs(E[:, :3, 3] - B[:, :3, 3]).max() < 6 * NOISE_M
        cos = (np.trace(np.einsum("nji,njk->nik", E[:, :3, :3], B[:, :3, :3]), axis1=1, axis2=2) - 1) / 2
        spread = np.linalg.norm(TEMPLATES[body] - TEMPLATES[body].mean(axis=0), axis=1).min()
        assert np.arccos(np.clip(cos, -1, 1)).max() < 5 * NOISE_M / spread  # the angle the noise can turn it
        assert 0.5 * NOISE_M < np.nanmedian(tr.mean_marker_error_m) < 2 * NOISE_M  # the fit residual
    assert all("fit residual median" in n for n in got.metadata.notes)


def test_bodies_by_name_and_units_from_point_units(take, tmp_path):
    rng = np.random.default_rng(1)
    m = _markers(take, rng, prefix=False, noise=0.0)
    a = write_c3d(m, tmp_path / "mm.c3d", 120.0, units="mm")
    b = write_c3d(m, tmp_path / "m.c3d", 120.0, units="m")
    bodies = {"nut": ["nut1", "nut2", "nut3", "nut4"]}
    with pytest.raises(MocapFormatError, match="no label has a 'Body:' prefix"):
        read_c3d(a)
    ta, tb = read_c3d(a, bodies=bodies), read_c3d(b, bodies=bodies)
    v = ta.body("nut").valid
    assert np.abs(ta.body("nut").positions_m[v] - tb.body("nut").positions_m[v]).max() < 1e-6


def test_gaps_fewer_than_three_markers_and_a_swapped_marker(take, tmp_path):
    m = _markers(take, np.random.default_rng(2))
    m["nut:M1"][100:110] = np.nan
    m["nut:M2"][105:120] = np.nan  # frames 105-109 keep 2 of 4 markers
    m["nut:M3"][300:305], m["hub:M1"][300:305] = m["hub:M1"][300:305].copy(), m["nut:M3"][300:305].copy()
    tr = read_c3d(write_c3d(m, tmp_path / "g.c3d", 120.0)).body("nut")
    assert not tr.valid[105:110].any() and tr.valid[100:105].all() and tr.valid[110:120].all()
    assert not tr.valid[300:305].any()  # the swapped marker leaves a residual far over 5 mm


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "mocap_io", *map(str, args)], capture_output=True, text=True, timeout=120)


def test_bad_files_are_one_error_line(take, tmp_path):
    m = _markers(take, np.random.default_rng(3))
    f = write_c3d(m, tmp_path / "t.c3d", 120.0)
    for args, message in [(["--body", "peg=A,B,C"], "no marker labelled 'A'"),
                          (["--body", "peg=nut:M1,nut:M2"], "needs 3 or more"),
                          (["--units", "m"], "POINT:UNITS is mm"),
                          (["--residual-tol-mm", "0"], "must be positive")]:
        r = _cli("convert", f, "--out", tmp_path / "o.csv", *args)
        assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    m2 = dict(m)
    m2["nut:M4"] = np.full_like(m["nut:M4"], np.nan)  # a marker never seen
    r = _cli("info", write_c3d(m2, tmp_path / "never.c3d", 120.0))
    assert r.returncode == 2 and "no frame sees all its 4 markers" in r.stderr
    data = f.read_bytes()
    for cut in (0.1, 0.5, 0.9):
        g = tmp_path / f"cut{cut}.c3d"
        g.write_bytes(data[:int(len(data) * cut)])
        r = _cli("convert", g, "--out", tmp_path / "o.csv")
        assert r.returncode in (0, 2) and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "o.csv").exists()


def test_markers_on_one_line_fix_no_rotation(take, tmp_path):
    """A body whose markers lie on one line is refused (the turn about the line is free; scipy's fit would
    warn and return any); a frame that sees only markers on one line of a good template is a gap."""
    T = take.body("lug_nut").poses()
    line = [[0.02, 0, 0], [0.04, 0, 0], [0.06, 0, 0]]
    m = {f"rod:M{k}": T[:, :3, :3] @ np.array(v) + T[:, :3, 3] for k, v in enumerate(line)}
    r = _cli("info", write_c3d(m, tmp_path / "line.c3d", 120.0))
    assert r.returncode == 2 and "lie on one line" in r.stderr and "Warning" not in r.stderr, r.stderr
    m["rod:M3"] = T[:, :3, :3] @ np.array([0.0, 0.03, 0.01]) + T[:, :3, 3]
    m["rod:M3"][200:210] = np.nan
    tr = read_c3d(write_c3d(m, tmp_path / "ok.c3d", 120.0)).body("rod")
    v = take.body("lug_nut").valid
    assert not tr.valid[200:210].any() and np.array_equal(tr.valid[:200], v[:200])
