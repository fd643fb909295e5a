"""OptiTrack Motive CSV export (format versions 1.21-1.24): the reader (the writer is :mod:`mocap_io.motive_writer`).

Layout of a Motive CSV (all versions): row 1 holds ``key,value`` metadata pairs; then descriptor rows
(Type, Name, ID, category such as Rotation/Position/Mean Marker Error) aligned column by column with the
axis row that starts with ``Frame``; then one data row per exported frame. Versions 1.21/1.22 have no
Type/Name/ID labels in column 2 and write ``Frame,Time``; 1.23+ write ``Frame,Time (Seconds)``; 1.24 may
add a ``TimeCode`` column. Everything here is read by header label, never by column position.
Motive's world is Y-up by default; tracks are rotated into our Z-up world on import (``up="y"``).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io._common import (UNIT_SCALE, drop_repeats, frame_jumps, frame_numbers, make_track, markers_to_world, no_rows,
                      rate_hz, times_from_column, unique_names)
from mocap_io._table import RowsUnconfirmed, Source, read_numeric
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata

__all__ = ["read_motive", "UNIT_SCALE"]

log = logging.getLogger(__name__)

_UNIT_NAMES = {"meters": "m", "centimeters": "cm", "millimeters": "mm", "m": "m", "cm": "cm", "mm": "mm"}
_FILE_UNIT_NAMES = {"m": "Meters", "cm": "Centimeters", "mm": "Millimeters"}
_EULER_ORDERS = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}
_SPECIAL_AXES = {"frame", "time", "time (seconds)", "timecode"}


def _metadata_pairs(row: list[str]) -> dict[str, str]:
    cells = [c.strip() for c in row]
    while cells and cells[-1] == "":
        cells.pop()
    out: dict[str, str] = {}
    i = 0
    while i < len(cells):
        key = cells[i]
        if key == "":
            i += 1
            continue
        out[key] = cells[i + 1] if i + 1 < len(cells) else ""
        i += 2
    return out


@dataclass(frozen=True)
class _Header:
    meta: dict
    axis: list  # the axis row's cells, stripped
    types: list
    names: list
    ids: list
    cats: list
    axis_row: int  # 1-based
    data_offset: int  # byte offset of the first data row


_LABELS = ("Type", "Name", "ID")
_CATEGORIES = {"Rotation", "Position", "Mean Marker Error", "Error Per Marker", "Marker Quality", "Mean Marker Quality"}


def _descriptor_rows(path, desc: list[tuple[int, list[str]]], axis_row: int) -> tuple[list, list, list, list]:
    """Type, Name, ID and category rows, found by their label in column 2 (Motive 1.23+). Files
    without labels (1.21, 1.22) have the four rows in that order; a mix, a repeat or a missing label is
    an error."""
    labelled = {r[1].strip(): (n, r) for n, r in desc if len(r) > 1 and r[1].strip()}
    unlabelled = [(n, r) for n, r in desc if not (len(r) > 1 and r[1].strip())]
    if labelled:
        unknown = [k for k in labelled if k not in _LABELS]
        if unknown:
            raise MocapFormatError(path, f"unknown descriptor row {unknown[0]!r} (expected Type, Name, ID)",
                                   row=labelled[unknown[0]][0])
        counts = {k: sum(1 for _, r in desc if len(r) > 1 and r[1].strip() == k) for k in labelled}
        twice = [k for k, c in counts.items() if c > 1]
        if twice:
            raise MocapFormatError(path, f"two descriptor rows are labelled {twice[0]!r}", row=axis_row)
        for k in ("Type", "Name"):
            if k not in labelled:
                raise MocapFormatError(path, f"no descriptor row labelled {k!r} before the 'Frame' row",
                                       row=axis_row)
        empty = not any(c.strip() for c in labelled["Type"][1][2:])  # a take with no asset columns
        if empty and not unlabelled:
            unlabelled = [(axis_row - 1, [])]
        if len(unlabelled) != 1:
            raise MocapFormatError(path, f"{len(unlabelled)} unlabelled descriptor rows before 'Frame': expected "
                                         "one, the category row (Rotation, Position, ...)", row=axis_row)
        ids = labelled["ID"][1] if "ID" in labelled else []
        return labelled["Type"][1], labelled["Name"][1], ids, unlabelled[0][1]
    if len(desc) != 4:
        raise MocapFormatError(path, f"{len(desc)} descriptor rows before 'Frame' and no Type/Name/ID labels: "
                                     "expected the four rows Type, Name, ID and category", row=axis_row)
    types, names, ids, cats = (r for _, r in desc)
    if any(c.strip() in _CATEGORIES for c in types) or not any(c.strip() in _CATEGORIES for c in cats) and any(
            c.strip() for c in cats[2:]):
        raise MocapFormatError(path, "the unlabelled descriptor rows are not in Motive's order (Type, Name, ID, "
                                     "category)", row=desc[0][0])
    return types, names, ids, cats


def _header(src: Source) -> _Header:
    path = src.path
    rows = src.csv_rows(64)
    if not rows or not rows[0][1] or rows[0][1][0].strip() != "Format Version":
        raise MocapFormatError(path, "not a Motive CSV export (row 1 does not start with 'Format Version')", row=1)
    axis_idx = next((i for i, (_, r) in enumerate(rows) if r and r[0].strip() == "Frame"), None)
    if axis_idx is None:
        raise MocapFormatError(path, "truncated header: no axis row starting with 'Frame'")
    desc = [(i + 1, r) for i, (_, r) in enumerate(rows[1:axis_idx], start=1) if any(c.strip() for c in r)]
    if len(desc) < 3:
        raise MocapFormatError(path, f"truncated header: {len(desc)} descriptor rows before 'Frame', expected 4",
                               row=axis_idx + 1)
    types, names, ids, cats = _descriptor_rows(path, desc, axis_idx + 1)
    data_offset = rows[axis_idx + 1][0] if axis_idx + 1 < len(rows) else src.size
    return _Header(_metadata_pairs(rows[0][1]), [c.strip() for c in rows[axis_idx][1]], types, names, ids, cats,
                   axis_idx + 1, data_offset)


def _groups(path, h: _Header) -> dict[tuple[str, str, str], dict[str, int]]:
    """Data columns grouped by asset (type, name, id), each as {"Rotation:X": column, ...}."""
    lab = lambda r, j: r[j].strip() if j < len(r) else ""  # noqa: E731
    groups: dict[tuple[str, str, str], dict[str, int]] = {}
    for j, a in enumerate(h.axis):
        if a.lower() in _SPECIAL_AXES or j == 0:
            continue
        t, n, i, c = lab(h.types, j), lab(h.names, j), lab(h.ids, j), lab(h.cats, j)
        if not t and not n:
            continue
        g = groups.setdefault((t, n, i), {})
        field = f"{c}:{a}" if a else c
        if field in g:
            raise MocapFormatError(path, f"column {j + 1} repeats {field!r} of {t} {n!r}", row=h.axis_row)
        g[field] = j
    return groups


def _units(path, meta: dict, units: str | None, notes: list[str]) -> tuple[str | None, str]:
    file_units = _UNIT_NAMES.get(meta.get("Length Units", "").strip().lower())
    if meta.get("Length Units", "").strip() and file_units is None:
        raise MocapFormatError(path, f"unknown Length Units {meta['Length Units']!r}", row=1)
    if units is not None and units != "auto":
        if units not in UNIT_SCALE:
            raise ValueError(f"units must be one of m, cm, mm, auto; not {units!r}")
        if file_units and file_units != units:
            notes.append(f"--units {units} overrides the file's {file_units}")
        return units, "argument"
    if file_units:
        return file_units, "file"
    if units == "auto":
        return None, ""  # decided after reading
    raise MocapFormatError(path, "the file has no 'Length Units' key: pass --units m, cm or mm (units= in "
                                 "Python), or --units auto for the magnitude heuristic", row=1)


def _rotation(path, name: str, g: dict, block: np.ndarray, col: dict, rot_type_raw: str,
              notes: list[str]) -> tuple[np.ndarray, str]:
    """(N, 4) xyzw quaternions in the file's world, and the rotation type."""
    quat_cols = [g.get(f"Rotation:{a}") for a in "XYZW"]
    if None not in quat_cols:
        return block[:, [col[c] for c in quat_cols]], "Quaternion"
    if None in quat_cols[:3]:
        raise MocapFormatError(path, f"rigid body {name!r} has no Rotation columns")
    order = rot_type_raw.upper() if rot_type_raw.upper() in _EULER_ORDERS else "XYZ"
    if rot_type_raw.upper() not in _EULER_ORDERS and not any(x.startswith("no Euler order") for x in notes):
        notes.append(f"no Euler order in 'Rotation Type' ({rot_type_raw or 'missing'}): assumed XYZ "
                     "(R = Rx Ry Rz), degrees")
    E = block[:, [col[c] for c in quat_cols[:3]]]
    ok = np.all(np.isfinite(E), axis=1)
    Q = np.full((len(E), 4), np.nan)
    if np.any(ok):  # columns are the X, Y, Z angles; the order names the composition R = R_a R_b R_c
        angles = E[ok][:, ["XYZ".index(ax) for ax in order]]
        Q[ok] = Rotation.from_euler(order, angles, degrees=True).as_quat()
    return Q, order


def _frozen(name: str, frames: np.ndarray, P: np.ndarray, Q: np.ndarray, valid: np.ndarray,
            min_frames: int) -> tuple[list[tuple[str, int, int]], np.ndarray]:
    """Runs of exactly repeated poses (a stalled stream, not a hand): (body, first frame, length) and the
    mask of the repeats after each run's first frame."""
    n = len(frames)
    same = np.zeros(n, dtype=bool)
    if n > 1:
        same[1:] = valid[1:] & valid[:-1] & np.all(P[1:] == P[:-1], axis=1) & np.all(Q[1:] == Q[:-1], axis=1)
    edges = np.diff(np.concatenate([[0], same.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    long = (ends - starts + 1) >= min_frames
    repeats = np.zeros(n, dtype=bool)
    for s0, e0 in zip(starts[long], ends[long]):
        repeats[s0:e0] = True
    runs = [(name, int(frames[s0 - 1]), int(e0 - s0 + 1)) for s0, e0 in zip(starts[long], ends[long])]
    return runs, repeats


def _columns(path, h: _Header, groups: dict) -> tuple[int | None, list[int], list[str]]:
    time_col = next((j for j, a in enumerate(h.axis) if a.lower().startswith("time") and a.lower() != "timecode"),
                    None)
    cols = sorted({0} | ({time_col} if time_col is not None else set())
                  | {j for (t, _, _), g in groups.items() for j in g.values()})
    lab = lambda r, j: r[j].strip() if j < len(r) else ""  # noqa: E731
    labels = [h.axis[j] if j in (0, time_col) else f"{lab(h.names, j)} {lab(h.cats, j)} {h.axis[j]}".strip()
              for j in cols]
    return time_col, cols, labels


def _times(path, h: _Header, frames, block, col, time_col, rows, notes) -> tuple[np.ndarray, float, float]:
    export_rate, capture_rate = (rate_hz(path, h.meta.get(k, ""), k, row=1)
                                 for k in ("Export Frame Rate", "Capture Frame Rate"))
    if time_col is not None:
        times, more = times_from_column(path, block[:, col[time_col]], frames, export_rate, rows, "Time")
        notes.extend(more)
    elif np.isfinite(export_rate):
        times = frames / export_rate
    else:
        raise MocapFormatError(path, "neither 'Export Frame Rate' nor a Time column", row=1)
    return times, export_rate, capture_rate


def read_motive(path, units: str | None = None, up: str = "y", frozen_as_occluded: bool = False,
                min_frozen_frames: int = 3, markers: bool = True) -> Take:
    """Read a Motive CSV export into a :class:`Take` (metres, Z-up, xyzw).

    ``units``: ``"m"|"cm"|"mm"`` overrides the file; required when the file has no ``Length Units``
    key, unless ``"auto"`` (heuristic: median |position| of rigid bodies > 20 -> mm, > 2 -> cm, else m;
    the guess is recorded in ``metadata.units_source``). ``up``: the source world's up axis
    (``"y"``, Motive's default, or ``"z"``). Times come from the ``Time`` column (see
    :func:`mocap_io._common.times_from_column`). Exactly repeated rigid-body poses over at least
    ``min_frozen_frames`` frames are reported in ``metadata.frozen_runs``; with ``frozen_as_occluded``
    the repeats after the first frame of such a run are marked occluded. ``markers=False`` skips the
    marker columns.
    Raises :class:`MocapFormatError` (one line: file, row, problem) for anything malformed.
    """
    if up not in ("y", "z"):
        raise ValueError(f"up must be 'y' or 'z', not {up!r}")
    src = Source.open(path)
    h = _header(src)
    groups = _groups(src.path, h)
    if not markers:
        groups = {k: g for k, g in groups.items() if k[0] == "Rigid Body"}
    args = (src, h, groups, units, up, frozen_as_occluded, min_frozen_frames)
    try:  # rows checked beside the work; a file the check does not confirm is read again, checked first
        return _body(*args, optimistic=True)
    except RowsUnconfirmed:
        return _body(*args, optimistic=False)


def _body(src: Source, h: _Header, groups: dict, units, up: str, frozen_as_occluded: bool, min_frozen_frames: int,
          optimistic: bool) -> Take:
    path = src.path
    notes: list[str] = []
    unit, units_source = _units(path, h.meta, units, notes)
    time_col, cols, labels = _columns(path, h, groups)
    blk = read_numeric(src, h.data_offset, h.axis_row + 1, cols, labels, optimistic=optimistic)
    with blk.confirmed():
        no_rows(path, len(blk.rows), "after the 'Frame' row", row=h.axis_row)
        col = {c: k for k, c in enumerate(cols)}
        frames = frame_numbers(path, blk.values[:, col[0]], blk.rows)
        keep, warnings = drop_repeats(path, frames, blk.rows, blk.values, "frame")
        block, rows, frames = (blk.values, blk.rows, frames) if keep.all() else (blk.values[keep], blk.rows[keep],
                                                                                 frames[keep])
        times, export_rate, capture_rate = _times(path, h, frames, block, col, time_col, rows, notes)
        notes.extend(frame_jumps(frames, rows))
        bodies, marker_cols, rotation_type = _assets(path, h, groups, block, col, notes)
        if unit is None:
            unit, units_source = _guess_units(path, bodies, block, marker_cols, col)
        names, renamed = unique_names([b[0] for b in bodies], [b[1] for b in bodies])
        done = [_track(name, body, frames, times, UNIT_SCALE[unit], up, path, rows, frozen_as_occluded,
                       min_frozen_frames) for name, body in zip(names, bodies)]
        marker_names, _ = unique_names([m[0] for m in marker_cols], [m[1] for m in marker_cols])
        marker_tracks = {k: markers_to_world(block[:, [col[c] for c in m[2]]], UNIT_SCALE[unit], up)
                         for k, m in zip(marker_names, marker_cols)}
    tracks = {name: tr for name, (tr, _) in zip(names, done)}
    warnings += renamed
    if not tracks:
        notes.append("no rigid body in the file")
    for w in warnings:
        log.warning("%s: %s", path, w)
    metadata = TakeMetadata(
        format="motive", version=h.meta.get("Format Version", ""), take_name=h.meta.get("Take Name", ""),
        capture_rate_hz=capture_rate, export_rate_hz=export_rate, units=unit, units_source=units_source,
        rotation_type=rotation_type if tracks else h.meta.get("Rotation Type", ""), up_axis=up,
        start_frame=int(frames[0]) if len(frames) else 0, capture_start_time=h.meta.get("Capture Start Time", ""),
        source_path=str(path), frozen_runs=tuple(r for _, runs in done for r in runs), notes=tuple(notes),
        warnings=tuple(warnings), time_source="Time column" if time_col is not None else "frame / Export Frame Rate")
    return Take(bodies=tracks, metadata=metadata, markers=marker_tracks)


def _track(name, body, frames, times, scale, up, path, rows, frozen_as_occluded, min_frozen_frames):
    """One rigid body's track and its frozen runs."""
    _, bid, P, Q, err = body
    tr = make_track(name, frames, times, P, Q, scale, up, err, bid, path=path, rows=rows)
    runs, repeats = _frozen(name, frames, P, Q, tr.valid, min_frozen_frames)
    if frozen_as_occluded and repeats.any():
        v = tr.valid & ~repeats
        tr = replace(tr, valid=v, positions_m=np.where(v[:, None], tr.positions_m, np.nan),
                     quaternions_xyzw=np.where(v[:, None], tr.quaternions_xyzw, np.nan),
                     mean_marker_error_m=np.where(v, tr.mean_marker_error_m, np.nan))
    return tr, runs


def _assets(path, h: _Header, groups: dict, block: np.ndarray, col: dict, notes: list[str]):
    """Rigid bodies as (name, id, P, Q, err) in file units and world, markers as (name, id, columns)."""
    bodies, marker_cols = [], []
    rotation_type = "Quaternion"
    rot_type_raw = h.meta.get("Rotation Type", "")
    for (t, name, bid), g in groups.items():
        pos_cols = [g.get(f"Position:{a}") for a in "XYZ"]
        if t == "Rigid Body":
            if None in pos_cols:
                raise MocapFormatError(path, f"rigid body {name!r} lacks Position X/Y/Z columns", row=h.axis_row)
            Q, rotation_type = _rotation(path, name, g, block, col, rot_type_raw, notes)
            err_col = g.get("Mean Marker Error", g.get("Error Per Marker"))
            err = block[:, col[err_col]] if err_col is not None else None
            bodies.append((name, bid, block[:, [col[c] for c in pos_cols]], Q, err))
        elif None not in pos_cols:
            marker_cols.append((name, bid, pos_cols))
    return bodies, marker_cols, rotation_type


def _guess_units(path, bodies, block, marker_cols, col) -> tuple[str, str]:
    P = [b[2][np.all(np.isfinite(b[2]), axis=1)] for b in bodies]
    M = [block[:, [col[c] for c in m[2]]] for m in marker_cols]
    M = [m[np.all(np.isfinite(m), axis=1)] for m in M]
    pool = np.concatenate([p for p in P if len(p)] or [m for m in M if len(m)] or [np.empty((0, 3))])
    med = float(np.median(np.abs(pool))) if len(pool) else 0.0
    unit = "mm" if med > 20 else ("cm" if med > 2 else "m")
    source = f"heuristic: median |position| {med:.3g} -> {unit}"
    log.info("%s: no 'Length Units' key; assumed %s (%s)", path, unit, source)
    return unit, source
