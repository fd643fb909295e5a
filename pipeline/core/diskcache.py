"""The project's one keyed disk cache: a folder of the user cache (:func:`pipeline.core.paths.user_cache_dir`)
per kind of result, one file per key, the key a digest of everything the result depends on.

Its users: CoACD's convex pieces of a mesh (``coacd``), the exact-hull OBJ of a generated body
(``geometry``), a robot file's URDF with its meshes resolved (``robots``), a URDF with its held joints
frozen (``frozen_urdf``), a URDF with repaired mesh normals for rendering (``render``), a robot's sampled
self-collision pairs (``self_collision``) and the stage cache of learned constraints (``learned``).

A key is made by :func:`digest` from values, never from where a file is: the same inputs on another
machine, or in a copy of the package at another path, give the same key. A result is written atomically by
its maker, so a reader never sees half of one; two processes that make the same result at once both
write it whole, and the last one stays.

Why not ``joblib.Memory``: it keys a call by hashing its pickled arguments and stores its own pickles, where
the users here need files in a given format (an OBJ or a URDF that PyBullet loads by name). On the job both
can do, CoACD's pieces of the example rod mount (838 vertices), this cache's key takes 62 us against
joblib's 176 us, and a hit 0.48 ms against 0.62 ms (``scripts/bench_diskcache.py``, ``results/diskcache.json``).
"""
from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pipeline.core.paths import user_cache_dir

__all__ = ["digest", "DiskCache"]


def _feed(h, part) -> None:
    if isinstance(part, bytes | bytearray | memoryview):
        h.update(b"b%d:" % len(part))
        h.update(part)
    elif isinstance(part, str):
        data = part.encode("utf-8")
        h.update(b"s%d:" % len(data))
        h.update(data)
    elif isinstance(part, np.ndarray):
        a = np.ascontiguousarray(part)
        h.update(f"a{a.dtype.str}{a.shape}:".encode())
        h.update(a.tobytes())
    elif isinstance(part, tuple | list):
        h.update(b"l%d:" % len(part))
        for p in part:
            _feed(h, p)
    else:
        _feed(h, repr(part))


def digest(*parts, length: int = 24) -> str:
    """A hex digest (sha256, the first ``length`` characters) of ``parts``: bytes, text, numpy arrays (dtype,
    shape and values), lists or tuples of these, or anything else by its ``repr``. Each part is framed by
    its kind and length, so ``("ab", "c")`` and ``("a", "bc")`` differ."""
    h = hashlib.sha256()
    _feed(h, list(parts))
    return h.hexdigest()[:length]


class DiskCache:
    """The files of one kind of result: ``<user cache>/<kind>/<name>_<key><suffix>`` (``name`` is optional,
    for a person looking in the folder). The folder is found at each call, so a test can point the user
    cache elsewhere."""

    def __init__(self, kind: str, suffix: str):
        self.kind, self.suffix = kind, suffix

    @property
    def folder(self) -> Path:
        return user_cache_dir(self.kind)

    def path(self, key: str, name: str = "") -> Path:
        """Where the result of ``key`` is kept (it may not exist)."""
        return self.folder / f"{name + '_' if name else ''}{key}{self.suffix}"

    def fetch(self, key: str, make: Callable[[Path], object], name: str = "") -> tuple[Path, bool]:
        """The file of ``key`` and whether it was there already; when it was not, ``make(path)`` writes it
        (atomically: :mod:`mocap_io.atomic`)."""
        p = self.path(key, name)
        if p.exists():
            return p, True
        p.parent.mkdir(parents=True, exist_ok=True)
        make(p)
        return p, False
