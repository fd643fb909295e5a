"""Shared by the readers: units, frame and time checks, row order, and track assembly in our world.

One behaviour for every format:

- zero data rows: :class:`MocapFormatError` "no data rows";
- frame numbers are integers from 0 to :data:`MAX_FRAME`; times are finite and at most
  :data:`MAX_ABS_TIME_S` in magnitude; positions at most :data:`MAX_ABS_POSITION_M` from the origin;
- a row that repeats the previous one exactly (same frame or time, same values) is dropped, and the
  count is given as a warning line; a repeated frame or time with other values, or one that goes back,
  is an error naming the row;
- times come from the file's own time column where it has one (checked against the frame numbers and
  the rate, a mismatch or a jump in the frame numbers is reported); where that column is only the
  frame number over the rate, rounded, the unrounded value is used.
"""
from __future__ import annotations

import numpy as np

from mocap_io._table import first_out_of_range
from mocap_io.errors import MocapFormatError
from mocap_io.take import RigidBodyTrack
from mocap_io.transforms import R_ZUP_FROM_YUP, linear_columns, matrix_to_quat, quat_continuous, quat_premultiply

__all__ = ["UNIT_SCALE", "MAX_FRAME", "MAX_ABS_TIME_S", "MAX_ABS_POSITION_M", "check_args",
           "fixed_units", "no_rows", "frame_numbers", "check_times", "times_from_column", "frame_jumps",
           "drop_repeats", "up_rotation", "check_positions", "rate_hz", "make_track", "markers_to_world",
           "unit_from_label", "unique_names", "quaternion_rows"]

UNIT_SCALE = {"m": 1.0, "cm": 0.01, "mm": 0.001}
#: Largest frame number accepted.
MAX_FRAME = 2**31 - 1
#: Largest |time| accepted, in seconds (about 3,000 years: epoch stamps pass, garbage does not).
MAX_ABS_TIME_S = 1e11
#: Largest |position| accepted, in metres.
MAX_ABS_POSITION_M = 1e6


def check_args(units: str | None, up: str | None) -> None:
    if units is not None and units not in (*UNIT_SCALE, "auto"):
        raise ValueError(f"units must be one of m, cm, mm (or auto), not {units!r}")
    if up is not None and up not in ("y", "z"):
        raise ValueError(f"up must be 'y' or 'z', not {up!r}")


def fixed_units(path, units: str | None, unit: str, what: str) -> None:
    """Formats whose length unit is fixed refuse a different ``units``, naming the flag."""
    check_args(units, None)
    if units not in (None, "auto", unit):
        raise MocapFormatError(path, f"--units {units} does not apply: {what} are in {_UNIT_WORD[unit]}")


_UNIT_WORD = {"m": "metres", "cm": "centimetres", "mm": "millimetres"}


def no_rows(path, n: int, what: str = "", row: int | None = None) -> None:
    if n == 0:
        raise MocapFormatError(path, f"no data rows{' ' + what if what else ''}", row=row)


def frame_numbers(path, f: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Frame numbers (int64) from a parsed column; missing, fractional or out-of-range cells raise."""
    bad = np.flatnonzero(np.isnan(f))
    if len(bad):
        raise MocapFormatError(path, "missing frame number", row=int(rows[bad[0]]))
    bad = np.flatnonzero((f < 0) | (f > MAX_FRAME))
    if len(bad):
        raise MocapFormatError(path, f"frame number {float(f[bad[0]]):g} is out of range (0 to {MAX_FRAME})",
                               row=int(rows[bad[0]]))
    bad = np.flatnonzero(f != np.round(f))
    if len(bad):
        raise MocapFormatError(path, f"frame number {float(f[bad[0]]):g} is not an integer", row=int(rows[bad[0]]))
    return f.astype(np.int64)


def check_times(path, t: np.ndarray, rows: np.ndarray, what: str) -> None:
    bad = np.flatnonzero(~(np.abs(t) <= MAX_ABS_TIME_S))
    if len(bad):
        v = float(t[bad[0]])
        problem = f"blank {what}" if np.isnan(v) else f"{what} {v:g} s is out of range (at most {MAX_ABS_TIME_S:g} s)"
        raise MocapFormatError(path, problem, row=int(rows[bad[0]]))


def _resolution(t: np.ndarray) -> float:
    """The decimal step the column is printed with (1e-9 when finer)."""
    for d in range(10):
        s = t * 10.0 ** d
        if np.all(np.abs(s - np.round(s)) < 1e-6 * max(1.0, float(np.max(np.abs(s))) * 1e-9)):
            return 10.0 ** -d
    return 1e-9


def times_from_column(path, t: np.ndarray, frames: np.ndarray, rate_hz: float, rows: np.ndarray,
                      what: str) -> tuple[np.ndarray, list[str]]:
    """The file's own times, checked against ``frames`` and ``rate_hz``; returns (times, notes).

    When the column is the frame number over the rate printed with fewer digits (Motive writes 6
    decimals, some exports milliseconds), the unrounded ``t0 + (frame - frame0) / rate`` is returned.
    A column that departs from the frames by more than half a frame, and frame numbers that jump, are
    reported in the notes; the column's times are kept."""
    check_times(path, t, rows, what)
    notes: list[str] = []
    back = np.flatnonzero(np.diff(t) <= 0)
    if len(back):
        i = int(back[0]) + 1
        raise MocapFormatError(path, f"{what} {t[i]:g} s does not come after {t[i - 1]:g} s (row {int(rows[i - 1])}) "
                                     "although the frame number does", row=int(rows[i]))
    if not (np.isfinite(rate_hz) and rate_hz > 0) or not len(t):
        return t, notes
    half = 0.5 * _resolution(t) + 1e-9
    offset = t[0] - frames[0] / rate_hz  # 0 where the column is the frame number over the rate
    expected = frames / rate_hz + (0.0 if abs(offset) <= half else offset)
    dev = np.abs(t - expected)
    worst = int(np.argmax(dev))
    if dev[worst] <= half:
        return expected, notes
    if dev[worst] > 0.5 / rate_hz:
        notes.append(f"the {what} column departs from frame / rate ({rate_hz:g} Hz) by up to "
                     f"{dev[worst]:.4g} s (row {int(rows[worst])}); times follow the {what} column")
    return t, notes


def frame_jumps(frames: np.ndarray, rows: np.ndarray) -> list[str]:
    """A note for frame numbers that skip (more than the usual step between rows)."""
    if len(frames) < 3:
        return []
    step = np.diff(frames)
    usual = int(np.median(step))
    jumps = np.flatnonzero(step > max(usual, 1))
    if not len(jumps):
        return []
    big = int(jumps[np.argmax(step[jumps])])
    return [f"frame numbers jump {len(jumps)} times (largest: by {int(step[big])} frames, from frame "
            f"{int(frames[big])} to {int(frames[big + 1])} at row {int(rows[big + 1])})"]


def drop_repeats(path, key: np.ndarray, rows: np.ndarray, values: np.ndarray, what: str,
                 unit: str = "") -> tuple[np.ndarray, list[str]]:
    """Rows whose ``key`` (frame or time) must increase: an exact repeat of the previous row is dropped
    (mask False, and a warning line counts them); a repeat with other values or a step back raises."""
    keep = np.ones(len(key), dtype=bool)
    if len(key) < 2:
        return keep, []
    d = np.diff(key)
    back = np.flatnonzero(d < 0)
    if len(back):
        i = int(back[0]) + 1
        raise MocapFormatError(path, f"{what} {key[i]:g}{unit} comes after {key[i - 1]:g}{unit} (row "
                                     f"{int(rows[i - 1])}): rows must be in time order", row=int(rows[i]))
    same = np.flatnonzero(d == 0) + 1
    if not len(same):
        return keep, []
    a, b = values[same], values[same - 1]
    equal = np.all((a == b) | (np.isnan(a) & np.isnan(b)), axis=1) if values.ndim == 2 else (a == b)
    if not np.all(equal):
        i = int(same[np.flatnonzero(~equal)[0]])
        raise MocapFormatError(path, f"{what} {key[i]:g}{unit} appears twice with different values (rows "
                                     f"{int(rows[i - 1])} and {int(rows[i])})", row=int(rows[i]))
    keep[same] = False
    return keep, [f"dropped {len(same)} repeated row{'s' if len(same) > 1 else ''} (same {what} and values as "
                  f"the row before; first at row {int(rows[same[0]])})"]


def up_rotation(up: str) -> np.ndarray:
    return R_ZUP_FROM_YUP if up == "y" else np.eye(3)


def check_positions(path, P_m: np.ndarray, rows: np.ndarray | None, name: str) -> None:
    at = first_out_of_range(P_m, MAX_ABS_POSITION_M)
    if at is not None:
        raise MocapFormatError(path, f"body {name!r}: position {np.abs(P_m[at[0]]).max():g} m from the origin is "
                                     f"out of range (at most {MAX_ABS_POSITION_M:g} m)",
                               row=int(rows[at[0]]) if rows is not None else None)


def rate_hz(path, text: str, what: str, row: int, required: bool = False) -> float:
    """A frame rate cell in Hz: NaN when blank (unless ``required``); not a number, or outside
    0-1e6 Hz, raises."""
    try:
        rate = float(text.strip() or "nan")
    except ValueError:
        raise MocapFormatError(path, f"{what} {text.strip()[:30]!r} is not a number", row=row) from None
    if np.isnan(rate) and required:
        raise MocapFormatError(path, f"no {what}", row=row)
    if not np.isnan(rate) and not 0 < rate <= 1e6:
        raise MocapFormatError(path, f"{what} {rate:g} is out of range (above 0, at most 1e6 Hz)", row=row)
    return rate


def make_track(name: str, frames: np.ndarray, times: np.ndarray, P_file: np.ndarray, R_or_Q: np.ndarray,
               scale: float, up: str, err_file: np.ndarray | None = None, body_id: str = "",
               path=None, rows: np.ndarray | None = None) -> RigidBodyTrack:
    """Build a track in our world (metres, Z-up) from positions in file units and rotations given as
    quaternions xyzw (N, 4) or matrices (N, 3, 3) in the source world. Rows with a blank cell become
    occluded; a quaternion whose norm is not 1 (but not 0) raises; quaternion signs are made continuous."""
    n = len(times)
    with np.errstate(invalid="ignore", over="ignore"):
        P = np.asarray(P_file, dtype=float) * scale
        if path is not None:
            check_positions(path, P, rows, name)
        rot = np.asarray(R_or_Q, dtype=float)
        Ru = up_rotation(up)
        if rot.ndim == 2:  # quaternions: rotated into the Z-up world as quaternions
            valid, Qn = _unit_quats(path, name, P, rot, rows)
            Qz = quat_premultiply(matrix_to_quat(Ru), Qn)  # NaN rows stay NaN
            Qz[~valid] = np.nan
        else:
            Qz = np.full((n, 4), np.nan)
            det = np.linalg.det(np.nan_to_num(rot))
            valid = (np.all(np.isfinite(P), axis=1) & np.all(np.isfinite(rot.reshape(n, 9)), axis=1)
                     & (np.abs(det - 1.0) < 0.02))
            if np.any(valid):
                U, _, Vt = np.linalg.svd(rot[valid])  # re-orthonormalise measured matrices
                Qz[valid] = matrix_to_quat(Ru @ (U @ Vt))
        Qz = quat_continuous(Qz, valid)
        Pz = linear_columns(P, Ru)
        Pz[~valid] = np.nan
        err = (np.full(n, np.nan) if err_file is None
               else np.where(valid, np.asarray(err_file, dtype=float) * scale, np.nan))
    return RigidBodyTrack(name=name, frames=np.asarray(frames, dtype=np.int64), times_s=np.asarray(times, dtype=float),
                          positions_m=Pz, quaternions_xyzw=Qz, valid=valid, mean_marker_error_m=err, body_id=body_id)


def quaternion_rows(Q: np.ndarray, P: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The norms of xyzw quaternions (n, 4); the rows that hold a unit one (within 1 %) and, where ``P`` is
    given, a whole position too; and the indices of the rows whose quaternion is set but is no unit one. A
    blank (NaN) or all-zero quaternion is an occlusion; a wrong one is an error for the reader to name."""
    qn = np.sqrt(np.einsum("ij,ij->i", Q, Q))  # NaN where a cell is blank
    finite = np.isfinite(qn) if P is None else np.isfinite(qn) & np.isfinite(P).all(axis=1)
    unit = finite & (np.abs(qn - 1.0) < 0.01)
    return qn, unit, np.flatnonzero(finite & ~unit & (qn > 1e-6))


def _unit_quats(path, name, P, Q, rows):
    """The rows with a full pose and a unit quaternion, and the quaternions normalised."""
    qn, valid, bad = quaternion_rows(Q, P)
    if len(bad) and path is not None:
        raise MocapFormatError(path, f"body {name!r}: quaternion norm {float(qn[bad[0]]):.3f} is not 1",
                               row=int(rows[bad[0]]) if rows is not None else None)
    return valid, Q / qn[:, None]


def markers_to_world(M_file: np.ndarray, scale: float, up: str) -> np.ndarray:
    with np.errstate(invalid="ignore", over="ignore"):  # NaN cells stay NaN
        return (np.asarray(M_file, dtype=float) * scale) @ up_rotation(up).T


def unit_from_label(label: str) -> str | None:
    return {"m": "m", "meters": "m", "metres": "m", "cm": "cm", "centimeters": "cm", "mm": "mm",
            "millimeters": "mm", "millimetres": "mm"}.get(label.strip().lower())


def unique_names(names: list[str], ids: list[str] | None = None) -> tuple[list[str], list[str]]:
    """Names made unique as Motive does: a repeat gets its ID (or its ordinal) in brackets. Returns the
    names and a warning line per renamed body."""
    out, warnings, seen = [], [], set()
    for k, name in enumerate(names):
        new = name
        if new in seen:
            tag = (ids[k] if ids and ids[k] else "")
            new = f"{name} ({tag})" if tag and f"{name} ({tag})" not in seen else name
            i = 2
            while new in seen:
                new, i = f"{name} ({i})", i + 1
            warnings.append(f"two rigid bodies are named {name!r}: the later one is read as {new!r}")
        seen.add(new)
        out.append(new)
    return out, warnings
