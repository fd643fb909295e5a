"""Speed and memory of the mocap importer on a long take, against a bare ``pandas.read_csv`` of the same file.

:func:`make_take` writes a Motive 1.23 take laid out like real long recordings: rigid bodies (quaternion,
position, mean marker error), their rigid-body markers (position and quality) and labelled markers, at
240 Hz, in millimetres, with occlusion gaps. Each measurement then runs in a fresh process (``python -c``),
so that its peak resident memory is its own: the bare read, ``python -m mocap_io convert``, and
``mocap_io.read``. Times are of the work alone (after the imports) and of the whole process.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io.atomic import atomic_write_with

__all__ = ["make_take", "measure", "MEASUREMENTS"]

_PROBE = """
import json, sys, time
t_start = time.perf_counter()
{imports}
t0 = time.perf_counter()
{work}
t1 = time.perf_counter()
print(json.dumps({{"work_s": t1 - t0, "imports_s": t0 - t_start,
                  "peak_rss_mb": int(next(l for l in open("/proc/self/status") if l.startswith("VmHWM")).split()[1])
                                 / 1024}}))
"""

#: name -> (imports, work): each runs in its own process with ``path`` and ``out`` defined.
MEASUREMENTS = {
    "pandas.read_csv (bare)": ("import pandas as pd",
                               "df = pd.read_csv(path, skiprows=7, header=None)"),
    "mocap_io convert": ("from mocap_io.__main__ import main",
                         "assert main(['convert', path, '--out', out]) == 0"),
    "mocap_io.read": ("import mocap_io", "take = mocap_io.read(path)"),
}


def _header(n_bodies: int, n_rb_markers: int, n_markers: int, n_frames: int) -> list[str]:
    types, names, ids, cats, axes = ["", "Type"], ["", "Name"], ["", "ID"], ["", ""], ["Frame", "Time (Seconds)"]

    def add(t, n, i, c, a):
        types.append(t), names.append(n), ids.append(i), cats.append(c), axes.append(a)

    for b in range(n_bodies):
        bid = f"{b + 1:032X}"
        for a in "XYZW":
            add("Rigid Body", f"body {b + 1}", bid, "Rotation", a)
        for a in "XYZ":
            add("Rigid Body", f"body {b + 1}", bid, "Position", a)
        add("Rigid Body", f"body {b + 1}", bid, "Mean Marker Error", "")
        for m in range(n_rb_markers):
            for a in "XYZ":
                add("Rigid Body Marker", f"body {b + 1}:Marker{m + 1}", f"{bid}{m}", "Position", a)
            add("Rigid Body Marker", f"body {b + 1}:Marker{m + 1}", f"{bid}{m}", "Marker Quality", "")
    for m in range(n_markers):
        for a in "XYZ":
            add("Marker", f"Unlabeled {1000 + m}", f"{m + 1:X}", "Position", a)
    meta = ["Format Version", "1.23", "Take Name", "long take", "Take Notes", "", "Capture Frame Rate", "240.000000",
            "Export Frame Rate", "240.000000", "Capture Start Time", "2026-12-01 10.00.00.000 AM",
            "Capture Start Frame", "0", "Total Frames in Take", str(n_frames), "Total Exported Frames", str(n_frames),
            "Rotation Type", "Quaternion", "Length Units", "Millimeters", "Coordinate Space", "Global"]
    return [",".join(meta), ""] + [",".join(r) for r in (types, names, ids, cats, axes)]


def make_take(path: Path, rng: np.random.Generator, n_bodies: int = 10, minutes: float = 10.0,
              rate_hz: float = 240.0, n_rb_markers: int = 0, n_markers: int = 1, chunk: int = 20_000) -> Path:
    """Write the long take (atomically); returns its path."""
    n = int(round(minutes * 60 * rate_hz))
    width = n_bodies * (8 + 4 * n_rb_markers) + 3 * n_markers

    def write(fh) -> None:
        fh.write(("\r\n".join(_header(n_bodies, n_rb_markers, n_markers, n)) + "\r\n").encode())
        for s in range(0, n, chunk):
            k = min(chunk, n - s)
            cols = []
            for _ in range(n_bodies):
                q = Rotation.random(k, random_state=int(rng.integers(1 << 31))).as_quat()
                cols += [q, rng.uniform(-2000, 2000, (k, 3)), rng.uniform(0, 0.5, (k, 1))]
                for _ in range(n_rb_markers):
                    cols += [rng.uniform(-2000, 2000, (k, 3)), rng.uniform(0.5, 1, (k, 1))]
            cols.append(rng.uniform(-2000, 2000, (k, 3 * n_markers)))
            block = np.hstack(cols)
            block[rng.random(block.shape) < 0.01] = np.nan  # occlusions
            frames = np.arange(s, s + k)
            lines = np.char.mod("%.6f", block).astype(object)
            lines[np.isnan(block)] = ""
            rows = [f"{f},{f / rate_hz:.6f}," + ",".join(r) for f, r in zip(frames, lines.tolist())]
            fh.write(("\r\n".join(rows) + "\r\n").encode())
        assert width == block.shape[1]

    return atomic_write_with(path, write)


def measure(name: str, path: Path, out: Path) -> dict:
    """One measurement in a fresh process: work and process seconds and peak resident memory (MB)."""
    imports, work = MEASUREMENTS[name]
    Path(out).unlink(missing_ok=True)  # replacing a previous output would time the file system's unlink
    code = f"path = {str(path)!r}; out = {str(out)!r}\n" + _PROBE.format(imports=imports, work=work)
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"{name} failed: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else r.returncode}")
    res = json.loads(r.stdout.strip().splitlines()[-1])
    res["process_s"] = wall
    return res

