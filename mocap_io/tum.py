"""TUM trajectory format: ``timestamp tx ty tz qx qy qz qw`` per line (white space or commas between the
values, metres, seconds, ``#`` comments). One body, named after the file unless ``body`` is given."""
from __future__ import annotations

import logging
import re

import numpy as np

from mocap_io._common import check_args, check_times, drop_repeats, fixed_units, make_track, no_rows
from mocap_io._table import Source, read_numeric
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata

__all__ = ["read_tum"]

log = logging.getLogger(__name__)

_SEPARATORS = bytes.maketrans(b",\t", b"  ")


def _normalised(src: Source) -> Source:
    """The same lines with comments blanked and every value separated by one space (row numbers kept)."""
    raw = src.raw.translate(_SEPARATORS)
    raw = re.sub(rb"(?m)^[ ]*#[^\r\n]*", b"", raw)
    raw = re.sub(rb" +", b" ", raw)
    raw = re.sub(rb"(?m)^ | (?=\r?$)", b"", raw)
    return Source.of_bytes(src.path, raw)


def read_tum(path, up: str = "z", body: str | None = None, units: str | None = None) -> Take:
    """Read a TUM trajectory. TUM is in metres: ``units`` may only confirm it."""
    check_args(units, up)
    src = Source.open(path)
    path = src.path
    fixed_units(path, units, "m", "TUM trajectories")
    norm = _normalised(src)
    blk = read_numeric(norm, 0, 1, list(range(8)), ["timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"],
                       sep=" ", min_cells=8, max_cells=8)
    no_rows(path, len(blk.rows), "(no TUM pose lines)")
    a, rows = blk.values, blk.rows
    check_times(path, a[:, 0], rows, "timestamp")
    keep, warnings = drop_repeats(path, a[:, 0], rows, a, "timestamp", " s")
    a, rows = a[keep], rows[keep]
    for w in warnings:
        log.warning("%s: %s", path, w)
    name = body or path.stem
    if not name:
        raise MocapFormatError(path, "the body needs a name: pass body=")
    tr = make_track(name, np.arange(len(a)), a[:, 0], a[:, 1:4], a[:, 4:8], 1.0, up, path=path, rows=rows)
    rate = 1.0 / float(np.median(np.diff(a[:, 0]))) if len(a) > 1 else float("nan")
    md = TakeMetadata(format="tum", capture_rate_hz=rate, export_rate_hz=rate, units="m",
                      units_source="TUM is in metres", up_axis=up, source_path=str(path), warnings=tuple(warnings),
                      time_source="timestamp column")
    return Take(bodies={name: tr}, metadata=md)
