"""Convex decomposition with CoACD (Wei et al., "Approximate convex decomposition for 3D meshes with
collision-aware concavity and tree search", SIGGRAPH 2022), cached by mesh content in the user cache
(``~/.cache/lfd_pr2/coacd/``), for the task bodies (:mod:`tasks.meshes`).

Imports only base modules, so every layer can use it."""
from __future__ import annotations

import hashlib
from importlib import metadata

import numpy as np

from mocap_io.atomic import atomic_write_npz
from pipeline.paths import user_cache_dir

__all__ = ["coacd_pieces"]


def _mesh_key(vertices: np.ndarray, faces: np.ndarray, threshold: float, max_pieces: int) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(np.round(np.asarray(vertices, dtype=float), 9)).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    h.update(f"{threshold}|{metadata.version('coacd')}".encode())
    if max_pieces > 0:
        h.update(f"|max{max_pieces}".encode())
    return h.hexdigest()[:24]


def coacd_pieces(vertices: np.ndarray, faces: np.ndarray, threshold: float, max_pieces: int = -1
                 ) -> tuple[list[np.ndarray], bool]:
    """CoACD's convex pieces of one mesh (vertex arrays), from the cache when it has them; and whether they
    came from the cache. ``threshold``: CoACD's concavity threshold (smaller: more, tighter pieces);
    ``max_pieces`` > 0 caps their number (CoACD merges the closest)."""
    import coacd  # noqa: PLC0415  (native library, 0.3 s to import; only loaded for a concave mesh)
    path = user_cache_dir("coacd") / f"{_mesh_key(vertices, faces, threshold, max_pieces)}.npz"
    if path.exists():
        with np.load(path) as z:
            return [z[k] for k in sorted(z.files, key=lambda s: int(s[1:]))], True
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(vertices, dtype=float), np.asarray(faces)), threshold=threshold,
                            max_convex_hull=max_pieces, seed=0)
    pieces = [np.asarray(v, dtype=float) for v, _f in parts]
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_npz(path, **{f"p{i}": p for i, p in enumerate(pieces)})
    return pieces, False
