"""Vicon Nexus CSV export: sections (``Trajectories``, ``Segments``, ...), each with its rate, a names row
(``Subject:Name`` over its first column), an axis row starting ``Frame,Sub Frame``, a units row, then data.
``Segments`` give RX, RY, RZ as a helical (axis-angle) vector, in the units row's ``deg`` (Nexus'
default) or ``rad``, and TX, TY, TZ. Vicon's world is Z-up; gaps are empty cells."""
from __future__ import annotations

import logging
import re

import numpy as np

from mocap_io._common import (UNIT_SCALE, check_args, drop_repeats, frame_jumps, frame_numbers, make_track, markers_to_world,
                      no_rows, rate_hz, unique_names, unit_from_label)
from mocap_io._table import Source, line_starts, read_numeric
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata
from mocap_io.transforms import rotvec_to_matrix

__all__ = ["read_vicon", "VICON_SECTIONS"]

log = logging.getLogger(__name__)

VICON_SECTIONS = ("Trajectories", "Segments", "Devices", "Joints", "Model Outputs", "Global Angle")
#: a section line: the section's name alone on a line (a line starts after LF, CRLF or a lone CR)
_SECTION_LINE = re.compile(rb"(?:\A|(?<=\n)|(?<=\r)(?!\n))(" + b"|".join(s.encode() for s in VICON_SECTIONS)
                           + rb")[ ,\t]*(?=\r|\n|\Z)")
_ANGLE_UNITS = {"deg": "deg", "degrees": "deg", "\u00b0": "deg", "rad": "rad", "radians": "rad"}


def _sections(src: Source) -> list[tuple[str, int, int, int]]:
    """(name, 1-based row, byte offset, end byte offset) of each section line."""
    found = [(m.group(1).decode(), m.start()) for m in _SECTION_LINE.finditer(src.raw)]
    starts = line_starts(np.frombuffer(src.raw, dtype=np.uint8)) if found else np.zeros(0)
    out = []
    for k, (name, off) in enumerate(found):
        end = found[k + 1][1] if k + 1 < len(found) else len(src.raw)
        out.append((name, int(np.searchsorted(starts, off, side="right")), off, end))
    return out


def _section_header(src: Source, name: str, row: int, off: int, end: int):
    """The rate, the (label, {axis: column}) groups, the units row, and the data's byte offset."""
    path = src.path
    lines = [(o, r) for o, r in src.csv_rows(6, start=off) if o < end]
    if len(lines) < 5:
        raise MocapFormatError(path, f"section {name}: truncated header", row=row)
    rate = rate_hz(path, (lines[1][1] or [""])[0], f"frame rate of section {name}", row=row + 1, required=True)
    names_row, axis, units_row = lines[2][1], [c.strip() for c in lines[3][1]], lines[4][1]
    if len(axis) < 2 or axis[0] != "Frame":
        raise MocapFormatError(path, f"section {name}: the axis row does not start with 'Frame'", row=row + 3)
    groups: list[tuple[str, dict[str, int]]] = []
    for j in range(2, len(axis)):
        label = names_row[j].strip() if j < len(names_row) else ""
        if label:
            groups.append((label, {}))
        if groups and axis[j]:
            if axis[j] in groups[-1][1]:
                raise MocapFormatError(path, f"section {name}: {groups[-1][0]!r} repeats column {axis[j]!r}",
                                       row=row + 3)
            groups[-1][1][axis[j]] = j
    data_off = lines[5][0] if len(lines) > 5 else end
    return rate, groups, units_row, data_off


def _unit(path, name, groups, units_row, keys, lookup, row, what) -> str | None:
    """The one unit the units row gives the ``keys`` columns (``lookup`` maps a cell to it), or None."""
    found = {units_row[j].strip() for _, g in groups for a, j in g.items()
             if a in keys and j < len(units_row) and units_row[j].strip()}
    mapped = {u: lookup(u) for u in found}
    bad = sorted(u for u, m in mapped.items() if m is None)
    if bad:
        raise MocapFormatError(path, f"section {name}: unknown {what} unit {bad[0]!r} in the units row", row=row)
    if len(set(mapped.values())) > 1:
        raise MocapFormatError(path, f"section {name}: mixed {what} units {sorted(found)}", row=row)
    return next(iter(mapped.values()), None)


def _section_tracks(src: Source, name: str, row: int, off: int, end: int, units, up, bodies, markers, notes):
    path = src.path
    rate, groups, units_row, data_off = _section_header(src, name, row, off, end)
    length = _unit(path, name, groups, units_row, ("X", "Y", "Z", "TX", "TY", "TZ"), unit_from_label, row + 4,
                   "length")
    unit = units if units not in (None, "auto") else length
    if unit is None:
        raise MocapFormatError(path, f"section {name}: no length unit in the units row: pass --units m, cm or mm",
                               row=row + 4)
    if units not in (None, "auto") and length and length != units:
        notes.append(f"--units {units} overrides the {name} section's {length}")
    cols = sorted({0} | {j for _, g in groups for j in g.values()})
    blk = read_numeric(src, data_off, row + 5, cols, [f"{name} column {j + 1}" for j in cols], end=end)
    no_rows(path, len(blk.rows), f"in section {name}", row=row)
    col = {c: k for k, c in enumerate(cols)}
    frames = frame_numbers(path, blk.values[:, 0], blk.rows)
    keep, warnings = drop_repeats(path, frames, blk.rows, blk.values, "frame")
    V, rows, frames = (blk.values, blk.rows, frames) if keep.all() else (blk.values[keep], blk.rows[keep], frames[keep])
    times = frames / rate
    notes += frame_jumps(frames, rows)
    scale = UNIT_SCALE[unit]
    pick = lambda g, axes: V[:, [col[g[a]] for a in axes]]  # noqa: E731
    if name == "Trajectories":
        for label, g in groups:
            if all(a in g for a in "XYZ"):
                markers[label] = markers_to_world(pick(g, "XYZ"), scale, up)
        return rate, unit, frames, warnings
    angle = _unit(path, name, groups, units_row, ("RX", "RY", "RZ"), lambda u: _ANGLE_UNITS.get(u.lower()), row + 4,
                  "angle") or "deg"
    labels, renamed = unique_names([label for label, _ in groups] if name == "Segments" else [])
    for label, (_, g) in zip(labels, groups):
        need = ["RX", "RY", "RZ", "TX", "TY", "TZ"]
        if not all(a in g for a in need):
            raise MocapFormatError(path, f"segment {label!r} lacks {', '.join(a for a in need if a not in g)}",
                                   row=row + 3)
        rv = pick(g, ["RX", "RY", "RZ"])
        rv = np.radians(rv) if angle == "deg" else rv
        ok = np.all(np.isfinite(rv), axis=1)
        R = np.full((len(frames), 3, 3), np.nan)
        if np.any(ok):
            R[ok] = rotvec_to_matrix(rv[ok])
        bodies[label] = make_track(label, frames, times, pick(g, ["TX", "TY", "TZ"]), R, scale, up, path=path,
                                   rows=rows)
    return rate, unit, frames, warnings + renamed


def read_vicon(path, units: str | None = None, up: str = "z", markers: bool = True) -> Take:
    """Read a Vicon Nexus CSV export (``Trajectories`` -> markers, ``Segments`` -> rigid bodies;
    ``markers=False`` skips ``Trajectories``)."""
    check_args(units, up)
    src = Source.open(path)
    path = src.path
    secs = _sections(src)
    if not secs:
        raise MocapFormatError(path, f"not a Vicon Nexus CSV (no section line such as {', '.join(VICON_SECTIONS[:2])})",
                               row=1)
    bodies, marker_tracks, notes, warnings = {}, {}, [], []
    rate, units_found, start = float("nan"), None, 0
    for name, row, off, end in secs:
        if name not in ("Trajectories", "Segments") or (name == "Trajectories" and not markers):
            notes.append(f"section {name} skipped")
            continue
        if name in [n for n, *_ in secs[:secs.index((name, row, off, end))]]:
            raise MocapFormatError(path, f"a second {name} section", row=row)
        r, units_found, frames, w = _section_tracks(src, name, row, off, end, units, up, bodies, marker_tracks,
                                                  notes)
        warnings += w
        if name == "Segments" or not np.isfinite(rate):
            rate, start = r, int(frames[0])
    if not bodies:
        notes.append("no rigid body (Segments section) in the file")
    for w in warnings:
        log.warning("%s: %s", path, w)
    md = TakeMetadata(format="vicon", version="nexus-csv", capture_rate_hz=rate, export_rate_hz=rate,
                      units=units_found or "", units_source="argument" if units not in (None, "auto") else "file",
                      rotation_type="helical axis" if bodies else "", up_axis=up, start_frame=start,
                      source_path=str(path), notes=tuple(notes), warnings=tuple(warnings),
                      time_source="frame / section rate")
    return Take(bodies=bodies, metadata=md, markers=marker_tracks)
