"""The canonical pose CSV: ``time,body,x,y,z,qx,qy,qz,qw`` (metres, Z-up, scalar-last quaternions), one
row per body per exported frame in time order, empty pose cells where the body was occluded.

Values are rounded to 9 decimals (1 nm, 1e-9 of a quaternion component) and printed in their shortest
form; the whole table is written by one pyarrow call, with no Python step per row."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv

from .atomic import atomic_write_with
from .take import Take
from .transforms import quat_continuous

__all__ = ["write_canonical", "CANONICAL_HEADER"]

CANONICAL_HEADER = "time,body,x,y,z,qx,qy,qz,qw"
_STRUCTURAL = (",", '"', "\n", "\r")


def _interleaved(tracks) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(time, body index, pose (n, 7), occluded) of all rows in time order, then body order, then each
    body's own row order. Bodies that share their times (Motive, Vicon, QTM) interleave by a reshape;
    others (ROS topics) by a sort."""
    B = len(tracks)
    if not B:
        return np.empty(0), np.empty(0, dtype=np.int32), np.empty((0, 7)), np.empty(0, dtype=bool)
    pose = [np.hstack([tr.positions_m, quat_continuous(tr.quaternions_xyzw, tr.valid)]) for tr in tracks]
    t0 = tracks[0].times_s
    if all(np.array_equal(tr.times_s, t0) for tr in tracks[1:]) and np.all(np.diff(t0) > 0):
        n = len(t0)
        return (np.repeat(t0, B), np.tile(np.arange(B, dtype=np.int32), n),
                np.stack(pose, axis=1).reshape(n * B, 7), ~np.stack([tr.valid for tr in tracks], axis=1).reshape(-1))
    t = np.concatenate([tr.times_s for tr in tracks])
    k = np.concatenate([np.full(len(tr.times_s), j, dtype=np.int32) for j, tr in enumerate(tracks)])
    i = np.concatenate([np.arange(len(tr.times_s)) for tr in tracks])
    order = np.lexsort((i, k, t))
    return t[order], k[order], np.concatenate(pose)[order], ~np.concatenate([tr.valid for tr in tracks])[order]


def _table(take: Take, names: list[str]) -> pa.Table:
    t, k, pose, missing = _interleaved([take.body(n) for n in names])  # body() raises KeyError naming it
    pose = np.round(pose, 9)
    body = pa.DictionaryArray.from_arrays(pa.array(k, type=pa.int32()), pa.array(names, type=pa.string()))
    cols = {"time": pa.array(np.round(t, 9)), "body": body}
    for c, name in enumerate(CANONICAL_HEADER.split(",")[2:]):
        cols[name] = pa.array(pose[:, c], mask=missing)
    return pa.table(cols)


def write_canonical(take: Take, path, bodies: list[str] | None = None) -> Path:
    """Write the take (or the named ``bodies``) as canonical CSV, atomically. Quaternion signs are
    continuous within each tracked run; frames of all bodies are interleaved in time order. Body names
    with a comma, quote or line break are quoted (RFC 4180)."""
    names = list(bodies or take.body_names)
    table = _table(take, names)
    quoting = "needed" if any(c in n for n in names for c in _STRUCTURAL) else "none"

    def write(fh) -> None:
        fh.write((CANONICAL_HEADER + "\n").encode())
        pa_csv.write_csv(table, fh, pa_csv.WriteOptions(include_header=False, quoting_style=quoting))

    return atomic_write_with(path, write)
