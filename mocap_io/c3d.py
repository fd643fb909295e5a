"""C3D files (biomechanics and many tracker setups): labelled markers, no rigid bodies, read with the pure-Python
``c3d`` package (a native reader crashed the whole process on some corrupt headers; this one raises).

A body is a set of its markers: by label prefix (``Peg:M1``, ``Peg:M2``, ... make body ``Peg``) or given
(``bodies={"peg": ["M1", "M2", "M3"]}``, ``--body peg=M1,M2,M3``). Its pose in each frame is the
least-squares rigid fit (Kabsch; ``scipy.spatial.transform.Rotation.align_vectors``) of its marker template
to the markers seen in that frame.

- The template is the markers' layout in the body: in the first frame that sees all of them, refined to
  the median, over every such frame, of the layout fitted back into that first one. The body's origin is
  the template's centroid, its axes the world's in that first frame: give the mesh's offset from it as
  ``T_body_object`` in the task file.
- A frame with fewer than 3 of the body's markers, or whose fit leaves an RMS residual above
  ``residual_tol_m`` (default 5 mm: a marker swapped or mislabelled), is a gap (occluded, never invented).
- Lengths are in the file's ``POINT:UNITS``; a marker is missing where its residual is negative (the C3D
  convention) or its coordinates are not finite or all zero. Times run from 0 at the first frame.
"""
from __future__ import annotations

import logging
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io._common import UNIT_SCALE, check_args, make_track, up_rotation
from mocap_io.atomic import atomic_write_with
from mocap_io.errors import MocapFormatError
from mocap_io.take import Take, TakeMetadata

__all__ = ["read_c3d", "write_c3d", "is_c3d", "bodies_by_prefix", "RESIDUAL_TOL_M"]

log = logging.getLogger(__name__)

RESIDUAL_TOL_M = 0.005
_UNITS = {"mm": "mm", "millimeters": "mm", "millimetres": "mm", "cm": "cm", "m": "m", "meters": "m", "metres": "m"}


def is_c3d(path) -> bool:
    """A C3D file: its first block starts with the parameter section's pointer and the magic byte 0x50."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(2)
    except OSError:
        return False
    return len(head) == 2 and head[1] == 0x50 and head[0] >= 2


def bodies_by_prefix(labels: list[str]) -> dict[str, list[str]]:
    """``{body: [labels]}`` of the labels written ``Body:Marker``; labels without a prefix belong to none."""
    out: dict[str, list[str]] = {}
    for label in labels:
        if ":" in label:
            out.setdefault(label.split(":", 1)[0].strip(), []).append(label)
    return out


class _File:
    """What the reader needs of a C3D file: labels, units, rate, first frame, the frame count the header
    promises, and the markers (frames, markers, 3) in file units with their residuals."""

    def __init__(self, path: Path):
        import c3d  # noqa: PLC0415 (loaded only for a C3D file)

        with warnings.catch_warnings(), open(path, "rb") as fh:
            warnings.simplefilter("ignore")  # "no analog data": no matter here
            r = c3d.Reader(fh)
            self.labels = [str(x).strip() for x in r.point_labels]
            units = r.get("POINT:UNITS")
            self.units = units.string_value.strip().lower() if units is not None else ""
            self.rate = float(r.point_rate)
            self.first = int(r.first_frame)
            self.promised = int(r.last_frame) - int(r.first_frame) + 1
            rows = [np.array(pts[:, :4], dtype=float) for _, pts, _ in r.read_frames()]
        n = len(self.labels)
        if rows and rows[0].shape[0] != n:
            raise ValueError(f"{rows[0].shape[0]} points per frame but {n} labels")
        data = np.stack(rows) if rows else np.zeros((0, n, 4))
        self.X, self.residual = data[:, :, :3], data[:, :, 3]


def _load(path: Path) -> _File:
    try:
        return _File(path)
    except MemoryError:
        raise MocapFormatError(path, "cannot read the C3D file (its header asks for more memory than there is)") from None
    except Exception as e:  # noqa: BLE001 - struct, ValueError, IndexError, ...: a file the reader cannot read
        text = str(e).splitlines()[0][:160] if str(e) else type(e).__name__
        raise MocapFormatError(path, f"cannot read the C3D file ({type(e).__name__}: {text})") from None


def _units(path, f: _File, units: str | None) -> str:
    said = _UNITS.get(f.units)
    if said is None and units is None:
        raise MocapFormatError(path, "POINT:UNITS is missing or unknown: pass --units")
    if said is not None and units is not None and units != said:
        raise MocapFormatError(path, f"--units {units} does not apply: POINT:UNITS is {said}")
    return said or units


def _markers(path, f: _File, scale: float) -> np.ndarray:
    """Marker positions (frames, markers, 3) in metres, NaN where a marker is missing."""
    if len(f.X) < f.promised:  # the frames the header promises are not all in the file
        raise MocapFormatError(path, f"truncated: the header promises {f.promised} frames, the file holds {len(f.X)}")
    if not len(f.X) or not len(f.labels):
        raise MocapFormatError(path, "no marker data")
    X = f.X * scale
    missing = ~np.isfinite(X).all(axis=2) | np.all(X == 0.0, axis=2) | ~(f.residual >= 0)
    X[missing] = np.nan
    dup = next((lb for k, lb in enumerate(f.labels) if lb in f.labels[:k]), None)
    if dup is not None:
        raise MocapFormatError(path, f"marker label {dup!r} appears twice")
    if np.any(np.abs(X[~missing]) > 1e4):
        raise MocapFormatError(path, f"a marker lies {float(np.nanmax(np.abs(X))):.3g} m out: check POINT:UNITS")
    return X


def _spread(A: np.ndarray) -> bool:
    """Do the points ``A`` (k, 3) fix a rotation: not all (nearly) on one line? On a line, the turn about it
    is free, and a fit would report any."""
    s = np.linalg.svd(A - A.mean(axis=0), compute_uv=False)
    return len(s) > 1 and s[1] > 0.01 * s[0]


def _template(path, name: str, M: np.ndarray) -> np.ndarray:
    """The body's marker layout (k, 3) about its centroid (see the module)."""
    full = np.flatnonzero(np.isfinite(M).all(axis=(1, 2)))
    if not len(full):
        most = int(np.isfinite(M).all(axis=2).sum(axis=1).max()) if len(M) else 0
        raise MocapFormatError(path, f"body {name!r}: no frame sees all its {M.shape[1]} markers (at most {most} at once)")
    ref = M[full[0]] - M[full[0]].mean(axis=0)
    if not _spread(ref):
        raise MocapFormatError(path, f"body {name!r}: its markers lie on one line, which leaves the turn about it "
                                     f"free: a rigid body needs 3 markers off one line")
    fitted = []
    for i in full[:: max(1, len(full) // 500)]:  # at most ~500 frames for the median
        X = M[i] - M[i].mean(axis=0)
        R, _ = Rotation.align_vectors(ref, X)
        fitted.append(R.apply(X))
    T = np.median(np.asarray(fitted), axis=0)
    return T - T.mean(axis=0)


def _fit(M: np.ndarray, tmpl: np.ndarray, tol: float):
    """Per frame: the pose (positions (n, 3), xyzw (n, 4)), its RMS residual (m), and why a frame is a gap:
    fewer than 3 of the body's markers seen, or only markers on one line of the template."""
    n = len(M)
    P, Q, res = np.full((n, 3), np.nan), np.full((n, 4), np.nan), np.full(n, np.nan)
    seen = np.isfinite(M).all(axis=2)
    few = seen.sum(axis=1) < 3
    for i in np.flatnonzero(~few):
        s = seen[i]
        if not _spread(tmpl[s]):
            few[i] = True
            continue
        A, B = tmpl[s], M[i][s]
        ca, cb = A.mean(axis=0), B.mean(axis=0)
        R, _ = Rotation.align_vectors(B - cb, A - ca)
        p = cb - R.apply(ca)
        r = float(np.sqrt(np.mean(np.sum((R.apply(A) + p - B) ** 2, axis=1))))
        res[i] = r
        if r <= tol:
            P[i], Q[i] = p, R.as_quat()
    return P, Q, res, few, ~few & ~(res <= tol)


def read_c3d(path, bodies: Mapping[str, list[str]] | None = None, residual_tol_m: float = RESIDUAL_TOL_M,
             units: str | None = None, up: str = "z") -> Take:
    """Rigid bodies from a C3D file's labelled markers (see the module)."""
    check_args(units, up)
    path = Path(path)
    if not residual_tol_m > 0:
        raise ValueError(f"residual_tol_m must be positive, not {residual_tol_m}")
    f = _load(path)
    u = _units(path, f, units)
    X = _markers(path, f, UNIT_SCALE[u])
    labels, rate = f.labels, f.rate
    if not 0 < rate <= 1e6:
        raise MocapFormatError(path, f"POINT:RATE {rate:g} is out of range")
    groups = dict(bodies) if bodies else bodies_by_prefix(labels)
    if not groups:
        raise MocapFormatError(path, f"no body: no label has a 'Body:' prefix; name the markers of each body "
                                     f"(--body NAME=M1,M2,M3; labels: {', '.join(labels[:12])})")
    frames = f.first + np.arange(len(X))
    times = (frames - f.first) / rate
    out, notes, markers = {}, [], {}
    Ru = up_rotation(up)
    for name, want in groups.items():
        missing = [m for m in want if m not in labels]
        if missing:
            raise MocapFormatError(path, f"body {name!r}: no marker labelled {missing[0]!r} (labels: {', '.join(labels[:12])})")
        if len(want) < 3:
            raise MocapFormatError(path, f"body {name!r}: {len(want)} markers; a rigid body needs 3 or more")
        M = X[:, [labels.index(m) for m in want]]
        tmpl = _template(path, name, M)
        P, Q, res, few, off = _fit(M, tmpl, residual_tol_m)
        out[name] = make_track(name, frames, times, P, Q, 1.0, up, np.where(np.isnan(P[:, 0]), np.nan, res))
        ok = res[np.isfinite(res)]
        notes.append(f"body {name!r}: {len(want)} markers; fit residual median {np.median(ok) * 1000 if len(ok) else float('nan'):.2f} mm, "
                     f"max {ok.max() * 1000 if len(ok) else float('nan'):.2f} mm; {int(few.sum())} frames with fewer than "
                     f"3 markers off one line, {int(off.sum())} over the {residual_tol_m * 1000:g} mm tolerance")
    for k, lb in enumerate(labels):
        markers[lb] = X[:, k] @ Ru.T
    md = TakeMetadata(format="c3d", capture_rate_hz=rate, export_rate_hz=rate, units=u, units_source="POINT:UNITS",
                      rotation_type="fitted to markers", up_axis=up, start_frame=f.first, source_path=str(path),
                      notes=tuple(notes), time_source="frame / POINT:RATE")
    return Take(bodies=out, metadata=md, markers=markers)


def write_c3d(markers: Mapping[str, np.ndarray], path, rate_hz: float, units: str = "mm") -> Path:
    """Markers ``{label: (n, 3) positions in metres}`` (NaN where missing) as a C3D file (float32 points, a
    negative residual where a marker is missing), atomically."""
    import c3d  # noqa: PLC0415

    labels = list(markers)
    X = np.stack([np.asarray(markers[k], dtype=float) for k in labels], axis=1) / UNIT_SCALE[units]  # (n, k, 3)
    seen = np.isfinite(X).all(axis=2)
    w = c3d.Writer(point_rate=float(rate_hz), point_units=f"{units:<4}")
    w.set_point_labels(labels)
    frames = []
    for k in range(len(X)):
        p = np.zeros((len(labels), 5), dtype=np.float32)
        p[:, :3] = np.where(seen[k][:, None], X[k], 0.0)
        p[:, 3] = np.where(seen[k], 0.0, -1.0)
        frames.append((p, np.zeros((0, 0), dtype=np.float32)))
    w.add_frames(frames)

    def write(fh):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w.write(fh)

    return atomic_write_with(Path(path), write)
