"""The keyed disk cache (:mod:`pipeline.core.diskcache`) against ``joblib.Memory`` on the same job: CoACD's
convex pieces of the example ring's rod mount (a concave mesh a user brings), made once, then fetched.

Measured per call, in the same process and run: the key alone (``digest`` against ``joblib.hash`` of the
same vertex and face arrays), and a cache hit (the pieces back from the disk)."""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from pipeline.core.convex import coacd_pieces
from pipeline.core.diskcache import digest

__all__ = ["diskcache_benchmark"]

MESH = Path(__file__).resolve().parents[2] / "tasks" / "examples" / "ring_off_rod" / "rod_mount.stl"


def _per_call_s(fn, repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def diskcache_benchmark(repeats: int = 200, threshold: float = 0.05) -> dict:
    """Median and spread (s per call) of the key and of a hit, ours and joblib's, and their ratios."""
    import joblib  # noqa: PLC0415 (a dependency of the benchmark only)

    m = trimesh.load(MESH, force="mesh")
    v, f = np.asarray(m.vertices, dtype=float) / 1000.0, np.asarray(m.faces)
    coacd_pieces(v, f, threshold)  # ours: made once (or already in the user cache)
    with tempfile.TemporaryDirectory() as d:
        mem = joblib.Memory(d, verbose=0)
        cached = mem.cache(lambda v, f, t: coacd_pieces(v, f, t)[0])
        cached(v, f, threshold)  # joblib: made once
        runs = {
            "key_ours": _per_call_s(lambda: digest(np.round(v, 9), f.astype(np.int64), threshold), repeats),
            "key_joblib": _per_call_s(lambda: joblib.hash((v, f, threshold)), repeats),
            "hit_ours": _per_call_s(lambda: coacd_pieces(v, f, threshold), repeats),
            "hit_joblib": _per_call_s(lambda: cached(v, f, threshold), repeats),
        }
    med = {k: statistics.median(x) for k, x in runs.items()}
    return {"mesh": MESH.name, "vertices": len(v), "faces": len(f), "repeats": repeats,
            "median_s": med, "min_s": {k: min(x) for k, x in runs.items()},
            "joblib_over_ours": {"key": med["key_joblib"] / med["key_ours"], "hit": med["hit_joblib"] / med["hit_ours"]},
            "joblib": joblib.__version__}
