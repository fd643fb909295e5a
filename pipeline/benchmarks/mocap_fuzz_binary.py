"""Mutation fuzzing of the binary inputs of ``python -m mocap_io``: ROS bags (every driver style, as .mcap,
.db3 and ROS 1 .bag) and C3D marker files, made from a small generated take, then mutated: the ways a
recording goes wrong (NaN, zero and non-unit quaternions, a TF chain without its ``/tf_static``, markers
swapped between bodies, a marker never seen, a topic or frame that is not there) and the ways a file breaks
(truncated, bytes overwritten). Each case is judged like a text case (:func:`pipeline.benchmarks.mocap_fuzz.judge`).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io import RigidBodyTrack, Take, TakeMetadata
from mocap_io.bag_writer import STYLES, write_take_bag
from mocap_io.c3d import write_c3d
from pipeline.benchmarks.mocap_fuzz import Case

__all__ = ["BINARY_OPS", "BINARY_KINDS", "mutate_binary", "small_take"]

BINARY_OPS = ("truncate_bytes", "flip_bytes", "nan_quaternion", "zero_quaternion", "scaled_quaternion",
              "no_tf_static", "swap_markers", "never_seen", "bad_topic", "bad_frame")
_BAG_OPS = ("nan_quaternion", "zero_quaternion", "scaled_quaternion", "no_tf_static", "bad_topic", "bad_frame")
_C3D_OPS = ("swap_markers", "never_seen")
#: (file name, bag style or "c3d", storage)
BINARY_KINDS = tuple((f"take{ext}", style, storage) for style in STYLES
                     for storage, ext in (("mcap", ".mcap"), ("sqlite3", ".db3"), ("ros1", ".bag"))) + (
    ("trial.c3d", "c3d", ""),)
_TEMPLATE = np.array([[0.03, 0, 0], [0, 0.04, 0], [0, 0, 0.05], [-0.02, -0.02, 0.01]])


def small_take(rng: np.random.Generator, n: int = 150, rate: float = 100.0) -> Take:
    """Two bodies wandering for ``n`` frames, a few frames occluded."""
    t = np.arange(n) / rate
    bodies = {}
    for k, name in enumerate(("peg", "fixture")):
        valid = rng.random(n) > 0.05
        P = np.cumsum(rng.normal(0, 0.002, (n, 3)), axis=0) + rng.uniform(-1, 1, 3)
        Q = Rotation.from_rotvec(np.cumsum(rng.normal(0, 0.01, (n, 3)), axis=0)).as_quat()
        P[~valid], Q[~valid] = np.nan, np.nan
        bodies[name] = RigidBodyTrack(name, np.arange(n), t, P, Q, valid, np.full(n, np.nan), str(k))
    return Take(bodies, TakeMetadata(format="generated", capture_rate_hz=rate, export_rate_hz=rate))


def _quaternions(take: Take, op: str, rng: np.random.Generator) -> Take:
    """Some tracked frames of one body given a NaN, zero or doubled quaternion."""
    name = str(rng.choice(list(take.bodies)))
    b = take.bodies[name]
    Q = b.quaternions_xyzw.copy()
    idx = rng.choice(np.flatnonzero(b.valid), size=int(rng.integers(1, 5)), replace=False)
    if op == "scaled_quaternion":
        Q[idx] *= 2.0
    else:
        Q[idx] = np.nan if op == "nan_quaternion" else 0.0
    return dataclasses.replace(take, bodies={**take.bodies, name: dataclasses.replace(b, quaternions_xyzw=Q)})


def _markers(take: Take, ops: tuple[str, ...], rng: np.random.Generator) -> dict:
    out = {}
    for name, b in take.bodies.items():
        T = b.poses()
        for k, m in enumerate(_TEMPLATE):
            out[f"{name}:M{k + 1}"] = T[:, :3, :3] @ m + T[:, :3, 3] + rng.normal(0, 2e-4, (len(T), 3))
    if "swap_markers" in ops:  # one marker of each body swapped for a stretch of frames
        a, c = int(rng.integers(0, 100)), int(rng.integers(1, 40))
        x, y = f"peg:M{int(rng.integers(1, 5))}", f"fixture:M{int(rng.integers(1, 5))}"
        out[x][a:a + c], out[y][a:a + c] = out[y][a:a + c].copy(), out[x][a:a + c].copy()
    if "never_seen" in ops:
        out[str(rng.choice(list(out)))][:] = np.nan
    return out


def _file(take: Take, kind: tuple, ops: tuple[str, ...], rng: np.random.Generator, tmp: Path) -> bytes:
    name, style, storage = kind
    f = tmp / f"source_{name}"
    if style == "c3d":
        write_c3d(_markers(take, ops, rng), f, take.metadata.capture_rate_hz)
    else:
        if style == "tf" and "no_tf_static" in ops:  # the bodies hang under 'mocap', which no /tf_static places
            write_take_bag(take, f, style=style, storage=storage, frame="mocap")
        else:
            static = ({"mocap": ("world", (0.5, -0.2, 0.1, 0.0, 0.0, 0.38268343, 0.92387953))} if style == "tf"
                      else None)
            write_take_bag(take, f, style=style, storage=storage, tf_static=static)
    data = f.read_bytes()
    f.unlink()
    return data


def _break(data: bytes, ops: tuple[str, ...], rng: np.random.Generator) -> bytes:
    d = bytearray(data)
    if "flip_bytes" in ops:
        for _ in range(int(rng.integers(1, 12))):
            i = int(rng.integers(0, min(len(d), 4096) if rng.random() < 0.6 else len(d)))
            d[i] = int(rng.integers(0, 256))
    if "truncate_bytes" in ops:
        d = d[:int(rng.integers(0, len(d)))]
    return bytes(d)


def mutate_binary(rng: np.random.Generator, tmp: Path) -> Case:
    """One binary case: a kind of file, zero to two recording mutations that apply to it, and sometimes a
    broken file. ``Case.bodies`` is 2 where the file stays whole and every body stays readable."""
    kind = BINARY_KINDS[int(rng.integers(len(BINARY_KINDS)))]
    take = small_take(rng)
    usable = _C3D_OPS if kind[1] == "c3d" else tuple(o for o in _BAG_OPS if o != "no_tf_static" or kind[1] == "tf")
    ops = tuple(dict.fromkeys(str(rng.choice(usable)) for _ in range(int(rng.integers(0, 3)))))
    ops += tuple(op for op, p in (("truncate_bytes", 0.25), ("flip_bytes", 0.25)) if rng.random() < p)
    for op in ops:
        if op.endswith("_quaternion"):
            take = _quaternions(take, op, rng)
    data = _break(_file(take, kind, ops, rng, tmp), ops, rng)
    args: tuple[str, ...] = ()
    if "bad_topic" in ops:
        args = ("--topic", "/vrpn/nothing/pose")
    elif "bad_frame" in ops:
        args = ("--frame", "lab")
    whole = not ({"truncate_bytes", "flip_bytes", "never_seen"} & set(ops)) and not args
    return Case(kind[0], data, args, ops, 2 if whole else None)
