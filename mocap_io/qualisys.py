"""Qualisys QTM 6D TSV export: ``KEY<TAB>value`` header lines (NO_OF_FRAMES, FREQUENCY, BODY_NAMES,
DATA_INCLUDED 6D, ...), a column header ``Frame Time X Y Z Roll Pitch Yaw Residual Rot[0] .. Rot[8]``
repeated per body (labels may carry the body name), then data. Positions in millimetres; ``Rot[0..8]``
is the rotation matrix in column-major order; QTM's world is Z-up. Missing bodies are NaN or all zeros.
Frames count from 1 and the ``Time`` column from 0: times are taken from the ``Time`` column."""
from __future__ import annotations

import logging
import re

import numpy as np

from mocap_io._common import (UNIT_SCALE, check_args, drop_repeats, fixed_units, frame_jumps, frame_numbers, make_track,
                      no_rows, rate_hz, times_from_column, unique_names)
from mocap_io._table import Source, read_numeric
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata

__all__ = ["read_qualisys"]

log = logging.getLogger(__name__)

_FIELD = re.compile(r"^(?:(?P<body>.+?)[ _])?(?P<f>X|Y|Z|Roll|Pitch|Yaw|Residual|Rot\[(?P<k>\d)\])$")
_BODY_FIELDS = ["X", "Y", "Z"] + [f"Rot[{k}]" for k in range(9)]


def _header(src: Source) -> tuple[dict[str, list[str]], int, int, list[str]]:
    """Metadata keys, the column header's 1-based row and byte offset of the next row, and its cells."""
    meta: dict[str, list[str]] = {}
    lines = src.head_lines(256)
    for i, (off, line) in enumerate(lines):
        cells = line.split("\t")
        first = cells[0].strip()
        if first in ("Frame", "Time"):
            nxt = lines[i + 1][0] if i + 1 < len(lines) else src.size
            return meta, i + 1, nxt, [c.strip() for c in cells]
        if re.fullmatch(r"[A-Z_0-9]+", first or "-"):
            meta[first] = [c.strip() for c in cells[1:]]
        elif line.strip():
            raise MocapFormatError(src.path, f"unexpected header line {line[:40]!r}", row=i + 1)
    if "DATA_INCLUDED" not in meta and "BODY_NAMES" not in meta:
        raise MocapFormatError(src.path, "not a Qualisys QTM 6D TSV export (no DATA_INCLUDED / BODY_NAMES)", row=1)
    raise MocapFormatError(src.path, "truncated header: no column header line starting with 'Frame'")


def _groups(head: list[str]) -> list[dict[str, int]]:
    groups: list[dict[str, int]] = []
    for j, lab in enumerate(head):
        m = _FIELD.match(lab)
        if not m:
            continue
        f = m.group("f")
        if f == "X" and (not groups or "X" in groups[-1]):
            groups.append({})
        if groups:
            groups[-1][f] = j
    return groups


def _bodies(path, meta: dict, head: list, head_row: int, included: str) -> tuple[list, list, list[str]]:
    """The bodies' names, their column groups and notes: none in an export without 6D data."""
    groups = _groups(head)
    names = [n for n in meta.get("BODY_NAMES", []) if n]
    notes: list[str] = []
    if included and "6D" not in included:
        groups = []
        notes.append(f"a Qualisys {included or 'non-6D'} export holds no rigid body: export 6D data")
    elif len(names) != len(groups):
        raise MocapFormatError(path, f"BODY_NAMES lists {len(names)} bodies but the column header has "
                                     f"{len(groups)}", row=head_row)
    for name, g in zip(names, groups):
        missing = [f for f in _BODY_FIELDS if f not in g]
        if missing:
            raise MocapFormatError(path, f"body {name!r} lacks columns {', '.join(missing)}", row=head_row)
    return names, groups, notes


def read_qualisys(path, units: str | None = None, up: str = "z") -> Take:
    """Read a QTM 6D TSV export. Times come from its ``Time`` column; positions are millimetres (the
    format's fixed unit: ``units`` may only confirm it)."""
    check_args(units, up)
    src = Source.open(path)
    path = src.path
    fixed_units(path, units, "mm", "Qualisys 6D TSV positions")
    meta, head_row, data_offset, head = _header(src)
    if "DATA_INCLUDED" not in meta and "BODY_NAMES" not in meta:
        raise MocapFormatError(path, "not a Qualisys QTM 6D TSV export (no DATA_INCLUDED / BODY_NAMES)", row=1)
    rate = rate_hz(path, (meta.get("FREQUENCY") or [""])[0], "FREQUENCY", row=1)
    included = " ".join(meta.get("DATA_INCLUDED", [])).upper()
    names, groups, notes = _bodies(path, meta, head, head_row, included)
    frame_col = head.index("Frame") if "Frame" in head else None
    time_col = head.index("Time") if "Time" in head else None
    cols = sorted({c for c in (frame_col, time_col) if c is not None} | {j for g in groups for j in g.values()})
    blk = read_numeric(src, data_offset, head_row + 1, cols, [head[j] for j in cols], sep="\t")
    no_rows(path, len(blk.rows), "after the column header", row=head_row)
    col = {c: k for k, c in enumerate(cols)}
    frames = (frame_numbers(path, blk.values[:, col[frame_col]], blk.rows) if frame_col is not None
              else np.arange(len(blk.rows)))
    keep, warnings = drop_repeats(path, frames, blk.rows, blk.values, "frame")
    V, rows, frames = (blk.values, blk.rows, frames) if keep.all() else (blk.values[keep], blk.rows[keep], frames[keep])
    if time_col is not None:
        times, more = times_from_column(path, V[:, col[time_col]], frames, rate, rows, "Time")
        notes += more
    elif np.isfinite(rate):
        times = (frames - 1) / rate  # QTM counts frames from 1
    else:
        raise MocapFormatError(path, "neither FREQUENCY nor a Time column", row=1)
    notes += frame_jumps(frames, rows)
    names, renamed = unique_names(names)
    warnings += renamed
    bodies = {}
    for name, g in zip(names, groups):
        R = V[:, [col[g[f"Rot[{k}]"]] for k in range(9)]].reshape(-1, 3, 3).transpose(0, 2, 1)  # column-major
        err = V[:, col[g["Residual"]]] if "Residual" in g else None
        P = V[:, [col[g["X"]], col[g["Y"]], col[g["Z"]]]]
        bodies[name] = make_track(name, frames, times, P, R, UNIT_SCALE["mm"], up, err, path=path, rows=rows)
    for w in warnings:
        log.warning("%s: %s", path, w)
    md = TakeMetadata(format="qualisys", version=(meta.get("FILE_VERSION") or [""])[0], capture_rate_hz=rate,
                      export_rate_hz=rate, units="mm", units_source="QTM 6D TSV positions are millimetres",
                      rotation_type="matrix (column-major)", up_axis=up, start_frame=int(frames[0]),
                      capture_start_time=" ".join(meta.get("TIME_STAMP", [])), source_path=str(path),
                      notes=tuple(notes + ([] if bodies else ["no rigid body in the file"])),
                      warnings=tuple(warnings),
                      time_source="Time column" if time_col is not None else "frame / FREQUENCY")
    return Take(bodies=bodies, metadata=md)
