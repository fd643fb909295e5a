"""ROS topic dumps of geometry_msgs/PoseStamped, geometry_msgs/TransformStamped and nav_msgs/Odometry.

- ROS1 ``rostopic echo -p`` CSV: a header ``%time,field.header.seq,field.header.stamp,...``; times are
  integer nanoseconds. Times come from ``header.stamp`` (the measurement time); ``%time`` (the receive
  time) is the fallback where the header has no stamp or every stamp is 0 (unset), or on request.
- ROS2 ``ros2 topic echo --csv``: no header; the message's fields flattened in order, the stamp split in
  ``sec,nanosec``. The layout is recognised by the number of columns (PoseStamped 10, TransformStamped 11,
  Odometry 89) or given with ``msg_type``.
Units are metres (fixed by the messages) and the world is whatever frame_id is (ROS REP 103: Z-up).
Bodies are named by child_frame_id (or the topic's frame_id for PoseStamped).
"""
from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from mocap_io._common import check_args, check_times, drop_repeats, fixed_units, make_track, no_rows
from mocap_io._table import Source, read_numeric
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata

__all__ = ["read_ros1", "read_ros2", "ROS2_LAYOUTS"]

log = logging.getLogger(__name__)

_ROS1_PREFIX = {"PoseStamped": "field.pose.", "TransformStamped": "field.transform.", "Odometry": "field.pose.pose."}
_POS = {"PoseStamped": ("position", "orientation"), "TransformStamped": ("translation", "rotation"),
        "Odometry": ("position", "orientation")}
#: ROS2 --csv column layouts: (n columns, index of child_frame_id or None, index of first position column)
ROS2_LAYOUTS = {"PoseStamped": (10, None, 3), "TransformStamped": (11, 3, 4), "Odometry": (89, 3, 4)}


def _integers(path, text: np.ndarray, rows: np.ndarray, what: str) -> np.ndarray:
    """Non-negative integer cells as float64, exactly up to 2**53; blank or non-integer cells raise."""
    s = pd.Series(text, dtype=object)
    ok = s.str.fullmatch(r"\d{1,20}").fillna(False).to_numpy(dtype=bool)
    if not ok.all():
        i = int(np.flatnonzero(~ok)[0])
        cell = str(text[i])
        raise MocapFormatError(path, f"blank {what}" if not cell else f"{what} {cell[:30]!r} is not a whole number",
                               row=int(rows[i]))
    return s.astype(float).to_numpy()


def _stamp_seconds(path, text: np.ndarray, rows: np.ndarray, what: str) -> np.ndarray:
    """ROS1 stamps: integer nanoseconds (split into seconds and nanoseconds so that no digit is lost
    before the sum), or decimal seconds."""
    s = pd.Series(text, dtype=object).astype(str)
    integer = s.str.fullmatch(r"\d+").to_numpy(dtype=bool)
    out = np.full(len(s), np.nan)
    if integer.any():
        digits = s[integer]
        long = digits.str.len().to_numpy() > 20
        if long.any():
            i = int(np.flatnonzero(integer)[np.flatnonzero(long)[0]])
            raise MocapFormatError(path, f"{what} {text[i][:30]}... ns is out of range", row=int(rows[i]))
        padded = digits.str.zfill(10)
        sec = padded.str[:-9].astype(float).to_numpy()
        nsec = padded.str[-9:].astype(float).to_numpy()
        out[integer] = sec + nsec * 1e-9
    if (~integer).any():
        rest = s[~integer].str.strip()
        num = pd.to_numeric(rest, errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(np.isnan(num))
        if len(bad):
            i = int(np.flatnonzero(~integer)[bad[0]])
            cell = str(text[i])
            raise MocapFormatError(path, f"blank {what}" if not cell.strip() else
                                   f"{what} {cell[:30]!r} is not a time", row=int(rows[i]))
        out[~integer] = num
    check_times(path, out, rows, what)
    return out


def _build(path, stamp_s, names, rows, P, Q, fmt, version, time_source, notes, up) -> Take:
    bodies, warnings = {}, []
    names = np.asarray(names, dtype=object)
    for name in dict.fromkeys(names.tolist()):
        idx = np.flatnonzero(names == name)
        keep, w = drop_repeats(path, stamp_s[idx], rows[idx], np.hstack([P[idx], Q[idx]]), f"{name!r} stamp", " s")
        idx = idx[keep]
        warnings += w
        bodies[name] = make_track(name, np.arange(len(idx)), stamp_s[idx], P[idx], Q[idx], 1.0, up, path=path,
                                  rows=rows[idx])
    for w in warnings:
        log.warning("%s: %s", path, w)
    rates = [1.0 / np.median(np.diff(b.times_s)) for b in bodies.values() if len(b.times_s) > 1]
    rate = float(np.median(rates)) if rates else float("nan")
    md = TakeMetadata(format=fmt, version=version, capture_rate_hz=rate, export_rate_hz=rate, units="m",
                      units_source="ROS messages are in metres", rotation_type="Quaternion", up_axis=up,
                      source_path=str(path), notes=tuple(notes), warnings=tuple(warnings),
                      time_source=time_source)
    return Take(bodies=bodies, metadata=md)


def _ros1_columns(path, head: list[str]) -> tuple[str, list[int]]:
    col = {h: j for j, h in enumerate(head)}
    kind = next((k for k, pre in (("Odometry", "field.pose.pose."), ("TransformStamped", "field.transform."),
                                  ("PoseStamped", "field.pose.")) if f"{pre}{_POS[k][0]}.x" in col), None)
    if kind is None:
        raise MocapFormatError(path, "no pose fields (PoseStamped, TransformStamped or Odometry) in the header", row=1)
    pre, (pn, qn) = _ROS1_PREFIX[kind], _POS[kind]
    want = [f"{pre}{pn}.{a}" for a in "xyz"] + [f"{pre}{qn}.{a}" for a in "xyzw"]
    missing = [w for w in want if w not in col]
    if missing:
        raise MocapFormatError(path, f"{kind}: header lacks {', '.join(missing)}", row=1)
    return kind, [col[w] for w in want]


def read_ros1(path, up: str = "z", use_receive_time: bool = False, units: str | None = None) -> Take:
    check_args(None, up)
    src = Source.open(path)
    path = src.path
    fixed_units(path, units, "m", "ROS messages")
    lines = src.csv_rows(2)
    if not lines or not lines[0][1] or lines[0][1][0].strip() != "%time":
        raise MocapFormatError(path, "not a ROS1 'rostopic echo -p' CSV (no '%time' header)", row=1)
    head = [c.strip() for c in lines[0][1]]
    if len(set(head)) != len(head):
        dup = next(h for h in head if head.count(h) > 1)
        raise MocapFormatError(path, f"the header names column {dup!r} twice", row=1)
    kind, pq = _ros1_columns(path, head)
    col = {h: j for j, h in enumerate(head)}
    stamp_col = col.get("field.header.stamp")
    name_col = col.get("field.child_frame_id", col.get("field.header.frame_id"))
    text_cols = tuple(c for c in (col["%time"], stamp_col, name_col) if c is not None)
    blk = read_numeric(src, lines[1][0] if len(lines) > 1 else src.size, 2, pq, [head[j] for j in pq],
                       min_cells=len(head), text_cols=text_cols)
    no_rows(path, len(blk.rows), "after the header", row=1)
    use = col["%time"] if use_receive_time or stamp_col is None else stamp_col
    notes = []
    if use == stamp_col and np.all(blk.text[stamp_col] == "0"):
        use = col["%time"]
        notes.append("times from %time (receive time): every header.stamp is 0")
    stamp = _stamp_seconds(path, blk.text[use], blk.rows, "%time" if use == col["%time"] else "header.stamp")
    source = "%time (receive time)" if use == col["%time"] else "header.stamp"
    if not notes:
        notes.append(f"times from {source}")
    names = blk.text[name_col] if name_col is not None else np.full(len(blk.rows), "", dtype=object)
    names = np.where(names == "", path.stem, names)
    return _build(path, stamp, names, blk.rows, blk.values[:, :3], blk.values[:, 3:], "ros1", kind, source, notes, up)


def read_ros2(path, up: str = "z", msg_type: str | None = None, units: str | None = None) -> Take:
    check_args(None, up)
    src = Source.open(path)
    path = src.path
    fixed_units(path, units, "m", "ROS messages")
    first = next(((off, r) for off, r in src.csv_rows(50) if any(c.strip() for c in r)), None)
    if first is None:
        raise MocapFormatError(path, "empty file")
    width = len(first[1])
    if msg_type is None:
        msg_type = next((k for k, (w, _, _) in ROS2_LAYOUTS.items() if w == width), None)
        if msg_type is None:
            raise MocapFormatError(path, f"{width} columns match no ROS2 --csv layout "
                                         f"({', '.join(f'{k} {v[0]}' for k, v in ROS2_LAYOUTS.items())})", row=1)
    if msg_type not in ROS2_LAYOUTS:
        raise ValueError(f"msg_type must be one of {', '.join(ROS2_LAYOUTS)}")
    w, ccol, p0 = ROS2_LAYOUTS[msg_type]
    name_col = ccol if ccol is not None else 2
    cols = list(range(p0, p0 + 7))
    blk = read_numeric(src, 0, 1, cols, [f"column {j + 1}" for j in cols], min_cells=w, text_cols=(0, 1, name_col))
    sec = _integers(path, blk.text[0], blk.rows, "stamp sec")
    nsec = _integers(path, blk.text[1], blk.rows, "stamp nanosec")
    stamp = sec + nsec * 1e-9
    check_times(path, stamp, blk.rows, "stamp")
    names = np.where(blk.text[name_col] == "", path.stem, blk.text[name_col])
    return _build(path, stamp, names, blk.rows, blk.values[:, :3], blk.values[:, 3:], "ros2", msg_type,
                  "header.stamp", ["times from header.stamp"], up)
