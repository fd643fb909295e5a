"""TF chains resolved to one fixed frame: the bodies of ``/tf`` and ``/tf_static``.

Every frame that a dynamic transform (``/tf``) moves is a body. Its pose in the fixed frame, at the stamps
of its own transform, is the product of the transforms from the fixed frame down to it: static ones as
they are, the other dynamic ones interpolated at those stamps (positions linearly, rotations by slerp),
and unknown (occluded) outside the span they were recorded in. The fixed frame is the one given, or the
root of the tree under which the most bodies hang.
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mocap_io._bag_streams import Stream, TfSamples, _stream
from mocap_io._common import quaternion_rows
from mocap_io.errors import MocapFormatError
from mocap_io.ros_types import TF_MESSAGE

__all__ = ["resolve_tf"]


def _parents(path, tf: TfSamples) -> dict[str, str]:
    """child -> parent; a frame with two parents is an error (TF is a tree)."""
    out: dict[str, str] = {}
    for parent, child in [*tf.static, *tf.dynamic]:
        if out.get(child, parent) != parent:
            raise MocapFormatError(path, f"/tf: frame {child!r} has two parents, {out[child]!r} and {parent!r}")
        out[child] = parent
    return out


def _chain(parents: dict, child: str, fixed: str) -> list[tuple[str, str]] | None:
    """The edges from ``fixed`` down to ``child`` (top first), or None when ``fixed`` is not above it."""
    edges, f, seen = [], child, set()
    while f != fixed:
        if f not in parents or f in seen:
            return None
        seen.add(f)
        edges.append((parents[f], f))
        f = parents[f]
    return edges[::-1]


def _fixed_frame(path, parents: dict, bodies: list[str], frame: str | None) -> str:
    frames = set(parents) | set(parents.values())
    if frame is not None:
        frame = frame.strip("/")
        if frame not in frames:
            raise MocapFormatError(path, f"frame {frame!r} is not in /tf (frames: {', '.join(sorted(frames))})")
        return frame
    roots = sorted(frames - set(parents))
    if not roots:
        raise MocapFormatError(path, f"/tf: the frames {', '.join(sorted(frames))} form a loop: no root to resolve to")
    return max(roots, key=lambda r: sum(_chain(parents, b, r) is not None for b in bodies))


def _rotations(path, q: np.ndarray, what: str, index: np.ndarray | None = None) -> tuple[Rotation, np.ndarray]:
    """Rotations of xyzw quaternions (n, 4), and which rows hold one: a blank (NaN) or zero quaternion is
    an occluded sample; one whose norm is not 1 is an error naming the message."""
    n, ok, bad = quaternion_rows(q)
    if len(bad):
        at = f", message {int(index[bad[0]])}" if index is not None else ""
        raise MocapFormatError(path, f"/tf{at}: {what}: quaternion norm {float(n[bad[0]]):.3f} is not 1")
    return Rotation.from_quat(np.where(ok[:, None], q, [0.0, 0.0, 0.0, 1.0])), ok


def _edge_at(path, tf: TfSamples, edge, t_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The edge's transform (positions (n, 3), rotations) at ``t_ns``; NaN outside its recorded span."""
    what = f"{edge[0]} -> {edge[1]}"
    if edge in tf.static:
        pq = np.asarray(tf.static[edge], dtype=float)
        R, ok = _rotations(path, np.repeat(pq[None, 3:], len(t_ns), axis=0), what + " (/tf_static)")
        P = np.where(ok[:, None], np.repeat(pq[None, :3], len(t_ns), axis=0), np.nan)
        return P, R
    s = tf.dynamic[edge]
    ts = np.asarray(s.stamps, dtype=np.int64)
    order = np.argsort(ts, kind="stable")
    ts, pq = ts[order], np.asarray(s.pq, dtype=float).reshape(-1, 7)[order]
    _, ok = _rotations(path, pq[:, 3:], what, np.asarray(s.index)[order])
    ok &= np.isfinite(pq[:, :3]).all(axis=1)
    ts, pq = ts[ok], pq[ok]  # occluded samples are left out of the interpolation
    if not len(ts):
        return np.full((len(t_ns), 3), np.nan), Rotation.identity(len(t_ns))
    ts, first = np.unique(ts, return_index=True)
    pq = pq[first]
    inside = (t_ns >= ts[0]) & (t_ns <= ts[-1])
    P = np.full((len(t_ns), 3), np.nan)
    q = np.tile([0.0, 0.0, 0.0, 1.0], (len(t_ns), 1))
    if inside.any():
        x = (t_ns[inside] - ts[0]).astype(float)
        xs = (ts - ts[0]).astype(float)
        P[inside] = np.stack([np.interp(x, xs, pq[:, k]) for k in range(3)], axis=1)
        q[inside] = (Slerp(xs, Rotation.from_quat(pq[:, 3:]))(x).as_quat() if len(ts) > 1
                     else np.repeat(pq[:1, 3:], int(inside.sum()), axis=0))
    return P, Rotation.from_quat(q)


def _body(path, tf: TfSamples, parents: dict, body: str, fixed: str) -> Stream | None:
    chain = _chain(parents, body, fixed)
    if chain is None:
        return None
    own = tf.dynamic[(parents[body], body)]
    t_ns = np.asarray(own.stamps, dtype=np.int64)
    P, R = np.zeros((len(t_ns), 3)), Rotation.identity(len(t_ns))
    for edge in chain:  # T_fixed_body = T_fixed_a @ T_a_b @ ... @ T_y_body
        if edge == (parents[body], body):
            pq = np.asarray(own.pq, dtype=float).reshape(-1, 7)
            Re, ok = _rotations(path, pq[:, 3:], f"{edge[0]} -> {body}", np.asarray(own.index))
            Pe = np.where(ok[:, None], pq[:, :3], np.nan)
        else:
            Pe, Re = _edge_at(path, tf, edge, t_ns)
        P, R = P + R.apply(Pe), R * Re
    Q = R.as_quat()
    Q[~np.isfinite(P).all(axis=1)] = np.nan
    return dataclasses.replace(_stream("/tf", TF_MESSAGE, body, fixed, own), P=P, Q=Q)


def resolve_tf(path, tf: TfSamples, frame: str | None, notes: list[str]) -> list[Stream]:
    """The bodies of ``tf`` (see the module) in the fixed frame ``frame`` (None: the busiest root)."""
    if not tf.dynamic:
        notes.append("/tf_static only: no frame moves, no body")
        return []
    parents = _parents(path, tf)
    bodies = list(dict.fromkeys(child for _, child in tf.dynamic))
    fixed = _fixed_frame(path, parents, bodies, frame)
    out = [s for s in (_body(path, tf, parents, b, fixed) for b in bodies) if s is not None]
    lost = [b for b in bodies if all(s.body != b for s in out)]
    if lost:
        notes.append(f"/tf: {', '.join(map(repr, lost))} not under frame {fixed!r}: left out")
    if not out:
        raise MocapFormatError(path, f"/tf: no moving frame is under {fixed!r}")
    notes.append(f"/tf chains resolved to frame {fixed!r}")
    return out
