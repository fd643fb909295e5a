"""OptiTrack Motive CSV export (format versions 1.21-1.24): the writer, for the synthetic demonstrations and
for tests (its reader is :mod:`mocap_io.motive`)."""
from __future__ import annotations

import csv
import io
import logging
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io._common import UNIT_SCALE
from mocap_io.motive import _EULER_ORDERS, _FILE_UNIT_NAMES
from mocap_io.atomic import atomic_write_text
from mocap_io.take import Take
from mocap_io.transforms import R_ZUP_FROM_YUP, quat_continuous, quat_to_matrix

__all__ = ["write_motive"]

log = logging.getLogger(__name__)


def _fmt(x: float) -> str:
    return "" if not np.isfinite(x) else f"{x:.6f}"


def write_motive(take: Take, path, version: str = "1.23", units: str = "mm", up: str = "y",
                 take_name: str | None = None, capture_start_time: str = "2026-12-01 10.00.00.000 AM",
                 rotation_type: str = "Quaternion") -> Path:
    """Write the take's rigid bodies as Motive writes them.

    ``rotation_type``: ``"Quaternion"`` (X, Y, Z, W columns) or an Euler order such as ``"XYZ"``
    (X, Y, Z angle columns in degrees; the order names the composition, R = R_X R_Y R_Z for XYZ).

    Poses in the take are in our Z-up world; they are written in a ``up``-axis world (Motive's default
    Y-up) in ``units``. Occluded frames are blank cells. The file appears atomically (temp + rename).
    Versions: "1.21", "1.22" (no Type/Name/ID labels, ``Frame,Time``, ``Error Per Marker``), "1.23",
    "1.24" (``Frame,Time (Seconds)``, ``Mean Marker Error``).
    """
    euler = _check_write_args(version, units, up, rotation_type)
    bodies = list(take.bodies.values())
    if not bodies:
        raise ValueError("write_motive: the take has no rigid body")
    frames = bodies[0].frames
    for b in bodies[1:]:
        if not np.array_equal(b.frames, frames):
            raise ValueError(f"write_motive: body {b.name!r} has different frames from {bodies[0].name!r}")
    md = take.metadata
    rate = md.export_rate_hz if np.isfinite(md.export_rate_hz) else 1.0 / np.median(np.diff(bodies[0].times_s))
    new = version >= "1.23"
    head = _write_meta(md, version, units, euler, take_name, capture_start_time, rate, frames)
    lead = ["", "Type"] if new else ["", ""]
    desc = (lead[:], ["", "Name"] if new else ["", ""], ["", "ID"] if new else ["", ""], ["", ""],
            ["Frame", "Time (Seconds)" if new else "Time"])
    cols = [_write_body(b, k, desc, euler, up, units, "Mean Marker Error" if new else "Error Per Marker")
            for k, b in enumerate(bodies)]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")
    w.writerow(head)
    w.writerow([])
    for r in desc:
        w.writerow(r)
    for i, f in enumerate(frames):
        row = [str(int(f)), f"{f / rate:.6f}"]
        for Q, P, E in cols:
            row += [_fmt(v) for v in Q[i]] + [_fmt(v) for v in P[i]] + [_fmt(E[i])]
        w.writerow(row)
    path = Path(path)
    atomic_write_text(path, buf.getvalue())
    return path


def _check_write_args(version: str, units: str, up: str, rotation_type: str) -> str | None:
    """The Euler order to write (None for quaternions), after checking the arguments."""
    if version not in ("1.21", "1.22", "1.23", "1.24"):
        raise ValueError(f"version must be one of 1.21, 1.22, 1.23, 1.24; not {version!r}")
    if units not in UNIT_SCALE:
        raise ValueError(f"units must be one of m, cm, mm; not {units!r}")
    if up not in ("y", "z"):
        raise ValueError(f"up must be 'y' or 'z', not {up!r}")
    euler = rotation_type.upper() if rotation_type != "Quaternion" else None
    if euler is not None and euler not in _EULER_ORDERS:
        raise ValueError(f"rotation_type must be 'Quaternion' or one of {', '.join(sorted(_EULER_ORDERS))}")
    return euler


def _write_meta(md, version, units, euler, take_name, capture_start_time, rate, frames) -> list[str]:
    """Row 1: the key, value pairs of the take."""
    cap = md.capture_rate_hz if np.isfinite(md.capture_rate_hz) else rate
    new = version >= "1.23"
    head = ["Format Version", version, "Take Name", take_name or md.take_name or "Take"]
    if new:
        head += ["Take Notes", ""]
    head += ["Capture Frame Rate", f"{cap:.6f}", "Export Frame Rate", f"{rate:.6f}",
             "Capture Start Time", capture_start_time]
    if new:
        head += ["Capture Start Frame", str(int(md.start_frame))]
    total = int(frames[-1] - frames[0] + 1) if len(frames) else 0
    head += ["Total Frames in Take", str(total), "Total Exported Frames", str(len(frames)),
             "Rotation Type", euler or "Quaternion", "Length Units", _FILE_UNIT_NAMES[units], "Coordinate Space", "Global"]
    return head


def _write_body(b, k: int, desc: tuple, euler: str | None, up: str, units: str, err_label: str):
    """One body's descriptor cells (appended to ``desc``) and its (rotation, position, error) columns in
    the file's world and units."""
    types, names, ids, cats, axes = desc
    bid = b.body_id or str(k + 1)
    for c, a in [("Rotation", x) for x in ("XYZ" if euler else "XYZW")] + [("Position", "X"), ("Position", "Y"),
                                                                         ("Position", "Z"), (err_label, "")]:
        types.append("Rigid Body")
        names.append(b.name)
        ids.append(bid)
        cats.append(c)
        axes.append(a)
    scale = 1.0 / UNIT_SCALE[units]
    R_back = R_ZUP_FROM_YUP.T if up == "y" else np.eye(3)
    n = len(b.frames)
    valid = b.valid & np.all(np.isfinite(b.positions_m), axis=1) & np.all(np.isfinite(b.quaternions_xyzw), axis=1)
    P = np.full((n, 3), np.nan)
    Q = np.full((n, 4), np.nan)
    if np.any(valid):
        P[valid] = b.positions_m[valid] @ R_back.T * scale
        Q[valid] = Rotation.from_matrix(R_back @ quat_to_matrix(b.quaternions_xyzw[valid])).as_quat()
        # keep the caller's sign convention (Motive does not force w >= 0)
        flip = np.sum(Q[valid] * b.quaternions_xyzw[valid], axis=1) < 0 if up == "z" else None
        if flip is not None:
            Q[np.flatnonzero(valid)[flip]] *= -1
        Q[valid] = quat_continuous(Q[valid])
    E = np.where(valid, b.mean_marker_error_m * scale if b.mean_marker_error_m is not None else np.nan, np.nan)
    if euler:  # angles about X, Y, Z (in that column order) of the composition named by the order
        A = np.full((n, 3), np.nan)
        if np.any(valid):
            ang = Rotation.from_quat(Q[valid]).as_euler(euler, degrees=True)
            A[valid] = ang[:, [euler.index(x) for x in "XYZ"]]
        Q = A
    return Q, P, E
