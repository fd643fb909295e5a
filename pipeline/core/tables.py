"""Typed reading of TOML tables for the project's data files (task files, robot files): every error names
the file, the table and the key, as ``path/task.toml: [moving] units: missing``; and pose tables.

Imports only :mod:`mocap_io.transforms` and :mod:`pipeline.core.errors`, so every layer can use it."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mocap_io.transforms import make_pose, quat_to_matrix, rpy_to_matrix
from pipeline.core.errors import InputError

__all__ = ["Table", "pose_table", "sub_pose"]


class Table:
    """One table of a task file: typed access that names the file and the key in every error, and a
    check that no unknown key is left."""

    def __init__(self, data, file: Path, name: str, error: type[InputError] = InputError):
        self.error = error
        if not isinstance(data, dict):
            raise error(f"{file}: [{name}] must be a table, not {type(data).__name__}")
        self.data, self.file, self.name, self.used = data, file, name, set()

    def err(self, key: str, msg: str) -> InputError:
        where = f"[{self.name}] " if self.name else ""
        return self.error(f"{self.file}: {where}{key}: {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str):
        self.used.add(key)
        return self.data.get(key)

    def get(self, key: str, kind, default=None, required: bool = False):
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.err(key, "missing")
            return default
        v = self.data[key]
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, kind) or (kind in (int, float) and isinstance(v, bool)):
            want = getattr(kind, "__name__", str(kind))
            raise self.err(key, f"must be a {want}, not {type(v).__name__} ({v!r})")
        return v

    def floats(self, key: str, n: int, default=None, required: bool = False) -> np.ndarray | None:
        v = self.get(key, list, default, required)
        if v is None:
            return None
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError):
            raise self.err(key, f"must be {n} numbers, not {v!r}") from None
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise self.err(key, f"must be {n} finite numbers, not {v!r}")
        return a

    def sub(self, key: str, required: bool = False) -> Table | None:
        v = self.get(key, dict, None, required)
        return None if v is None else Table(v, self.file, f"{self.name}.{key}" if self.name else key, self.error)

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise self.err(extra[0], f"unknown key (known here: {', '.join(sorted(self.used))})")


def pose_table(t: Table | None) -> np.ndarray | None:
    """A pose table: ``xyz_m`` and at most one of ``rpy_deg``, ``rpy_rad``, ``quat_xyzw``, ``rotation``
    (3 rows of 3); or ``matrix`` (4 rows of 4)."""
    if t is None:
        return None
    if t.has("matrix"):
        M = t.get("matrix", list)
        try:
            T = np.array(M, dtype=float)
        except (TypeError, ValueError):
            raise t.err("matrix", "must be 4 rows of 4 numbers") from None
        if T.shape != (4, 4):
            raise t.err("matrix", "must be 4 rows of 4 numbers")
        R = T[:3, :3]
        p = T[:3, 3]
    else:
        p = t.floats("xyz_m", 3, default=[0.0, 0.0, 0.0])
        given = [k for k in ("rpy_deg", "rpy_rad", "quat_xyzw", "rotation") if t.has(k)]
        if len(given) > 1:
            raise t.err(given[1], f"give one rotation, not both {given[0]} and {given[1]}")
        if not given:
            R = np.eye(3)
        elif given[0] == "rpy_deg":
            R = rpy_to_matrix(np.radians(t.floats("rpy_deg", 3)))
        elif given[0] == "rpy_rad":
            R = rpy_to_matrix(t.floats("rpy_rad", 3))
        elif given[0] == "quat_xyzw":
            q = t.floats("quat_xyzw", 4)
            if not 0.5 < np.linalg.norm(q) < 2.0:
                raise t.err("quat_xyzw", f"not a unit quaternion (norm {np.linalg.norm(q):.3f})")
            R = quat_to_matrix(q / np.linalg.norm(q))
        else:
            try:
                R = np.array(t.get("rotation", list), dtype=float)
            except (TypeError, ValueError):
                raise t.err("rotation", "must be 3 rows of 3 numbers") from None
            if R.shape != (3, 3):
                raise t.err("rotation", "must be 3 rows of 3 numbers")
    if not (np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0):
        raise t.err("rotation" if not t.has("matrix") else "matrix", "is not a rotation (R^T R != I or det < 0)")
    t.done()
    return make_pose(R, p)


def sub_pose(t: Table, key: str, required: bool = False, identity: bool = False) -> np.ndarray | None:
    """The pose table ``key`` of ``t``; when it is not given, None (or the identity with ``identity``)."""
    T = pose_table(t.sub(key, required))
    return np.eye(4) if T is None and identity else T
