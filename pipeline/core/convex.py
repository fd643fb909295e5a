"""Convex decomposition with CoACD (Wei et al., "Approximate convex decomposition for 3D meshes with
collision-aware concavity and tree search", SIGGRAPH 2022), cached by mesh content in the user cache
(``~/.cache/lfd_narrow_passages/coacd/``, :mod:`pipeline.core.diskcache`), for the task bodies (:mod:`tasks.meshes`).

Imports only base modules, so every layer can use it."""
from __future__ import annotations

import functools
from importlib import metadata

import numpy as np

from mocap_io.atomic import atomic_write_npz
from pipeline.core.diskcache import DiskCache, digest

__all__ = ["coacd_pieces"]


_PIECES = DiskCache("coacd", ".npz")


@functools.cache
def _coacd_version() -> str:
    return metadata.version("coacd")  # 0.5 ms a call: once per process


def _mesh_key(vertices: np.ndarray, faces: np.ndarray, threshold: float, max_pieces: int) -> str:
    return digest(np.round(np.asarray(vertices, dtype=float), 9), np.asarray(faces, dtype=np.int64), float(threshold),
                  _coacd_version(), int(max_pieces))


def coacd_pieces(vertices: np.ndarray, faces: np.ndarray, threshold: float, max_pieces: int = -1
                 ) -> tuple[list[np.ndarray], bool]:
    """CoACD's convex pieces of one mesh (vertex arrays), from the cache when it has them; and whether they
    came from the cache. ``threshold``: CoACD's concavity threshold (smaller: more, tighter pieces);
    ``max_pieces`` > 0 caps their number (CoACD merges the closest)."""
    import coacd  # noqa: PLC0415  (native library, 0.3 s to import; only loaded for a concave mesh)
    key = _mesh_key(vertices, faces, threshold, max_pieces)
    path = _PIECES.path(key)
    if path.exists():
        with np.load(path) as z:  # the pieces' vertices end to end, and how many each has
            return np.split(z["vertices"], np.cumsum(z["counts"])[:-1]), True
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, dtype=float), np.asarray(faces)), threshold=threshold,
                            max_convex_hull=max_pieces, seed=0)
    pieces = [np.asarray(v, dtype=float) for v, _f in parts]
    _PIECES.fetch(key, lambda f: atomic_write_npz(f, vertices=np.concatenate(pieces),
                                                    counts=np.array([len(p) for p in pieces])))
    return pieces, False
