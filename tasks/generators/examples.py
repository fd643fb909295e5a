"""The two example user tasks, as a user would bring them: meshes (STL, millimetres) made here, a
task file, and a demonstration recorded in another tool's format by a generator of its own (not
the paper tasks' generator): ``tasks/examples/peg_in_hole`` (a 23 mm square peg into a 24.6 mm square blind hole:
0.8 mm a side; Vicon Nexus CSV, 100 Hz, Z-up world, a pause and a wiggle in the hole) and
``tasks/examples/ring_off_rod`` (a disc with a bore slid off a rod that bends 50 degrees sideways: 1.5 mm radial;
Qualisys QTM 6D TSV, 150 Hz, occlusion gaps).

Needs ``trimesh`` with ``manifold3d`` for the boolean operations (``pip install manifold3d``); only this
generator does, the pipeline reads the written STL files."""
from __future__ import annotations

import tomllib

from dataclasses import dataclass
from typing import Callable
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from mocap_io.atomic import atomic_write_bytes, atomic_write_text
from mocap_io.transforms import make_pose, rotvec_to_matrix
from tasks.templates import fill, template_text

__all__ = ["EXAMPLES", "EXAMPLE_NAMES", "write_example"]

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PEG_SIDE_MM, HOLE_SIDE_MM, HOLE_DEPTH_MM, PEG_LEN_MM = 23.0, 24.6, 45.0, 90.0
ROD_R_MM, RING_IN_MM, RING_OUT_MM, RING_T_MM = 6.0, 7.5, 45.0, 8.0
ROD_STRAIGHT_MM, BEND_R_MM, BEND_DEG, ROD_TIP_MM = 80.0, 50.0, 50.0, 45.0


def _smooth(n: int) -> np.ndarray:
    """Minimum-jerk s(tau) on n samples."""
    t = np.linspace(0.0, 1.0, n)
    return t ** 3 * (10 - 15 * t + 6 * t ** 2)


def _interp(T0: np.ndarray, T1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Poses from T0 to T1 at parameters s (straight line, rotation on the geodesic)."""
    w = Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).as_rotvec()
    out = np.repeat(T0[None], len(s), axis=0)
    out[:, :3, :3] = T0[:3, :3] @ Rotation.from_rotvec(s[:, None] * w).as_matrix()
    out[:, :3, 3] = T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3])
    return out


def _hold(T: np.ndarray, n: int) -> np.ndarray:
    return np.repeat(T[None], n, axis=0)


def _noisy(path: np.ndarray, rate: float, rng: np.random.Generator, pos_m: float, rot_rad: float) -> np.ndarray:
    """Hand tremor (two sinusoids near 9 Hz) and marker noise on the poses."""
    n = len(path)
    t = np.arange(n) / rate
    dp = sum(pos_m * np.sin(2 * np.pi * rng.uniform(7, 11, 3) * t[:, None] + rng.uniform(0, 6.3, 3)) for _ in range(2))
    dp = dp + rng.normal(0, pos_m / 2, (n, 3))
    dr = rng.normal(0, rot_rad, (n, 3))
    out = path.copy()
    out[:, :3, 3] += dp
    out[:, :3, :3] = np.einsum("nij,njk->nik", out[:, :3, :3], Rotation.from_rotvec(dr).as_matrix())
    return out


def _gaps(n: int, rate: float, rng: np.random.Generator, k: int, max_s: float) -> np.ndarray:
    """A tracked mask with ``k`` occlusion gaps of up to ``max_s`` seconds."""
    ok = np.ones(n, dtype=bool)
    for _ in range(k):
        a = int(rng.integers(int(0.1 * n), int(0.9 * n)))
        ok[a:a + int(rng.uniform(0.03, max_s) * rate)] = False
    return ok


# ------------------------------------------------------------------------------------------------ meshes
def _peg_meshes() -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    """The fixture (origin at the hole's mouth, z out of the face) and the peg (origin at its centre)."""
    plate = trimesh.creation.box([120.0, 120.0, 60.0], trimesh.transformations.translation_matrix([0, 0, -30.0]))
    hole = trimesh.creation.box([HOLE_SIDE_MM, HOLE_SIDE_MM, HOLE_DEPTH_MM + 1.0],
                                trimesh.transformations.translation_matrix([0, 0, -HOLE_DEPTH_MM / 2 + 0.5]))
    fixture = plate.difference(hole)
    peg = trimesh.creation.box([PEG_SIDE_MM, PEG_SIDE_MM, PEG_LEN_MM])
    return fixture, peg


def _rod_centerline(n_arc: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Points (k, 3) and unit tangents of the rod's centre line (mm, mount frame): straight along z, an arc
    bending sideways towards +x, straight again to the tip."""
    pts = [np.array([0.0, 0.0, -5.0]), np.array([0.0, 0.0, ROD_STRAIGHT_MM])]
    tang = [np.array([0.0, 0.0, 1.0])] * 2
    for a in np.radians(np.linspace(0, BEND_DEG, n_arc + 1))[1:]:
        pts.append(np.array([BEND_R_MM * (1 - np.cos(a)), 0.0, ROD_STRAIGHT_MM + BEND_R_MM * np.sin(a)]))
        tang.append(np.array([np.sin(a), 0.0, np.cos(a)]))
    pts.append(pts[-1] + ROD_TIP_MM * tang[-1])
    tang.append(tang[-1])
    return np.array(pts), np.array(tang)


def _rod_meshes() -> tuple[trimesh.Trimesh, trimesh.Trimesh]:
    """The mount plate with the bent rod (origin at the rod's root on the plate, z along the rod), and the
    disc (origin at its centre, z along its axis)."""
    parts = [trimesh.creation.box([90.0, 90.0, 12.0], trimesh.transformations.translation_matrix([0, 0, -6.0]))]
    pts, _ = _rod_centerline()
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        L = float(np.linalg.norm(d))
        cap = trimesh.creation.capsule(height=L, radius=ROD_R_MM, count=[24, 24])
        T = make_pose(_rotation_z_to(d / L), (a + b) / 2)
        cap.apply_transform(T)
        parts.append(cap)
    mount = trimesh.boolean.union(parts)
    ring = trimesh.creation.annulus(r_min=RING_IN_MM, r_max=RING_OUT_MM, height=RING_T_MM, sections=48)
    return mount, ring


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, u)
    s = np.linalg.norm(axis)
    if s < 1e-12:
        return np.eye(3) if u[2] > 0 else np.diag([1.0, -1.0, -1.0])
    return rotvec_to_matrix(axis / s * np.arctan2(s, np.dot(z, u)))


# ------------------------------------------------------------------------------------------- demo paths
def _peg_path(rate: float, rng: np.random.Generator) -> np.ndarray:
    """The peg in the fixture frame (m): brought from the side, lined up, pushed in with a pause halfway
    and a sideways wiggle inside the clearance, then held seated."""
    mm = 0.001
    R_away = Rotation.from_euler("xyz", [12, -18, 25], degrees=True).as_matrix()
    start = make_pose(R_away, np.array([60.0, 35.0, 150.0]) * mm)
    pre = make_pose(np.eye(3), np.array([0.2, -0.1, PEG_LEN_MM / 2 + 6.0]) * mm)  # the tip 6 mm out
    mid = make_pose(np.eye(3), np.array([0.0, 0.0, 0.55 * HOLE_DEPTH_MM + 5]) * mm)
    seat = make_pose(np.eye(3), np.array([0.0, 0.0, PEG_LEN_MM / 2 - HOLE_DEPTH_MM + 4.0]) * mm)
    n = lambda s: int(s * rate)  # noqa: E731
    approach = _interp(start, pre, _smooth(n(2.2)))
    into = _interp(pre, mid, _smooth(n(1.4)))
    wig = _hold(mid, n(1.0))
    wig[:, 0, 3] += 0.0004 * np.sin(np.linspace(0, 4 * np.pi, len(wig)))  # +-0.4 mm of the 0.8 mm
    home = _interp(mid, seat, _smooth(n(1.3)))
    return np.concatenate([_hold(start, n(1.0)), approach, _hold(pre, n(0.4)), into, wig, home, _hold(seat, n(1.2))])


def _ring_path(rate: float, rng: np.random.Generator) -> np.ndarray:
    """The disc in the mount frame (m): slid from the rod's root along the centre line, round the bend,
    off the tip, then carried away and down."""
    pts, tang = _rod_centerline(40)
    y0 = np.array([0.0, 1.0, 0.0])
    frames = []
    for p, t in zip(pts[1:], tang[1:]):
        y = y0 - np.dot(y0, t) * t
        y /= np.linalg.norm(y)
        R = np.column_stack([np.cross(y, t), y, t])
        frames.append(make_pose(R, p * 0.001))
    tip = frames[-1]
    off = tip.copy()
    off[:3, 3] += tip[:3, 2] * 0.030
    root = frames[0].copy()
    root[:3, 3] = np.array([0.0, 0.0, 0.050])  # clear of the plate: the gripper's palm is wider than the disc
    away = make_pose(off[:3, :3] @ Rotation.from_euler("xyz", [-10, 8, 15], degrees=True).as_matrix(),
                     off[:3, 3] + np.array([0.03, 0.05, 0.03]))
    keys = [root] + frames + [off]
    d = np.r_[0.0, np.cumsum([np.linalg.norm(b[:3, 3] - a[:3, 3]) for a, b in zip(keys[:-1], keys[1:])])]
    n = int(3.6 * rate)
    s = _smooth(n) * d[-1]
    slide = np.empty((n, 4, 4))
    for i, si in enumerate(s):
        k = min(int(np.searchsorted(d, si, side="right")) - 1, len(keys) - 2)
        u = (si - d[k]) / max(d[k + 1] - d[k], 1e-12)
        slide[i] = _interp(keys[k], keys[k + 1], np.array([u]))[0]
    carry = _interp(off, away, _smooth(int(1.8 * rate)))
    return np.concatenate([_hold(root, int(1.1 * rate)), slide, carry, _hold(away, int(0.9 * rate))])


# ---------------------------------------------------------------------------------------------- writers
def _vicon_csv(rate: float, bodies: dict) -> str:
    """Vicon Nexus ``Segments`` CSV: helical RX RY RZ in degrees, TX TY TZ in mm, gaps as empty cells."""
    names = list(bodies)
    n = len(next(iter(bodies.values()))[0])
    lines = ["Segments", f"{rate:g}", ",," + ",".join(f"{nm},,,,," for nm in names),
             "Frame,Sub Frame," + ",".join("RX,RY,RZ,TX,TY,TZ" for _ in names),
             ",," + ",".join("deg,deg,deg,mm,mm,mm" for _ in names)]
    for i in range(n):
        cells = [str(i + 1), "0"]
        for nm in names:
            T, ok = bodies[nm]
            if not ok[i]:
                cells += [""] * 6
                continue
            rv = np.degrees(Rotation.from_matrix(T[i, :3, :3]).as_rotvec())
            cells += [f"{v:.5f}" for v in rv] + [f"{v:.4f}" for v in T[i, :3, 3] * 1000]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def _qualisys_tsv(rate: float, bodies: dict) -> str:
    """QTM 6D TSV: X Y Z in mm, Rot[0..8] column-major, NaN where a body is not tracked."""
    names = list(bodies)
    n = len(next(iter(bodies.values()))[0])
    fields = ["X", "Y", "Z", "Roll", "Pitch", "Yaw", "Residual"] + [f"Rot[{k}]" for k in range(9)]
    head = [f"NO_OF_FRAMES\t{n}", "NO_OF_CAMERAS\t12", f"NO_OF_BODIES\t{len(names)}", f"FREQUENCY\t{rate:g}",
            "NO_OF_ANALOG\t0", "ANALOG_FREQUENCY\t0", "DESCRIPTION\t--", "TIME_STAMP\t2026-11-30, 14:02:11.250\t8812.4",
            "DATA_INCLUDED\t6D", "BODY_NAMES\t" + "\t".join(names),
            "Frame\tTime\t" + "\t".join("\t".join(fields) for _ in names)]
    for i in range(n):
        cells = [str(i + 1), f"{i / rate:.5f}"]
        for nm in names:
            T, ok = bodies[nm]
            if not ok[i]:
                cells += ["NaN"] * 16
                continue
            rpy = Rotation.from_matrix(T[i, :3, :3]).as_euler("xyz", degrees=True)
            cells += [f"{v:.4f}" for v in T[i, :3, 3] * 1000] + [f"{v:.4f}" for v in rpy] + ["0.9"]
            cells += [f"{v:.7f}" for v in T[i, :3, :3].flatten(order="F")]
        lines_cells = "\t".join(cells)
        head.append(lines_cells)
    return "\n".join(head) + "\n"


def _track(T_lab_ref: np.ndarray, T_ref_obj: np.ndarray, rate: float, rng: np.random.Generator, k_gaps: int,
           max_gap_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The moving body's and the reference body's noisy lab poses and tracked masks."""
    T_lab_obj = np.einsum("ij,njk->nik", T_lab_ref, _noisy(T_ref_obj, rate, rng, 0.00012, np.radians(0.08)))
    ref = _noisy(_hold(T_lab_ref, len(T_ref_obj)), rate, rng, 0.00008, np.radians(0.05))
    return T_lab_obj, _gaps(len(T_lab_obj), rate, rng, k_gaps, max_gap_s), ref, _gaps(len(ref), rate, rng, 2, 0.05)


# ------------------------------------------------------------------------------------------------ tasks
def _write_mesh(m: trimesh.Trimesh, path: Path) -> None:
    assert m.is_watertight, path
    atomic_write_bytes(path, m.export(file_type="stl"))


@dataclass(frozen=True)
class _Example:
    """One example: its seed and take rate, the meshes (file name -> mesh) and the object's path in the
    reference frame (from the rate and the generator), where the reference body stands in the lab (turned
    ``lab_yaw_deg`` about the vertical, standing as in its task file, so the take keeps its gravity), the
    occlusion gaps (number, longest s), the take (file name, writer, moving and reference body names) and
    the half height of the stand under the reference body (m)."""

    seed: int
    rate_hz: float
    meshes: Callable[[], dict]
    path: Callable[[float, np.random.Generator], np.ndarray]
    lab_yaw_deg: float
    lab_xyz_m: tuple
    gaps: tuple[int, float]
    take: tuple[str, Callable[[float, dict], str], str, str]
    stand_half_m: float


_EXAMPLES = {
    "peg_in_hole": _Example(7, 100.0, lambda: dict(zip(("fixture.stl", "peg.stl"), _peg_meshes())), _peg_path,
                            117, (1.31, -0.42, 0.93), (4, 0.12),
                            ("take_vicon.csv", _vicon_csv, "PegRig:peg", "Fixture:base"), (0.72 - 0.06) / 2),
    "ring_off_rod": _Example(11, 150.0, lambda: dict(zip(("rod_mount.stl", "disc.stl"), _rod_meshes())),
                             _ring_path, -64, (-0.55, 2.04, 1.12), (5, 0.1),
                             ("take_6D.tsv", _qualisys_tsv, "disc", "rod_mount"), (0.74 - 0.045) / 2),
}


def write_example(name: str, out: Path) -> Path:
    """Write the example ``name`` into ``out``: its meshes (STL), its take (the bodies in name order) and its
    task file, from the template of the same name."""
    ex = _EXAMPLES[name]
    rng = np.random.default_rng(ex.seed)
    out.mkdir(parents=True, exist_ok=True)
    for file, mesh in ex.meshes().items():
        _write_mesh(mesh, out / file)
    path = ex.path(ex.rate_hz, rng)
    T_lab_ref = make_pose(Rotation.from_euler("z", ex.lab_yaw_deg, degrees=True).as_matrix()
                          @ Rotation.from_euler("x", 90, degrees=True).as_matrix(), list(ex.lab_xyz_m))
    T_obj, ok_obj, T_ref, ok_ref = _track(T_lab_ref, path, ex.rate_hz, rng, *ex.gaps)
    file, writer, moving, reference = ex.take
    bodies = {moving: (T_obj, ok_obj), reference: (T_ref, ok_ref)}
    atomic_write_text(out / file, writer(ex.rate_hz, dict(sorted(bodies.items()))))
    h = round(ex.stand_half_m, 4)  # the stand reaches from the floor to the reference body
    xy = list(tomllib.loads(template_text(name))["obstacles"][0]["pose"]["xyz_m"][:2])
    atomic_write_text(out / "task.toml", fill(name, {"obstacles.0.box_half_extents_m": [0.05, 0.05, h],
                                                     "obstacles.0.pose.xyz_m": [*xy, h]}))
    return out


#: the examples' names, in the order they are written
EXAMPLE_NAMES = tuple(_EXAMPLES)
