"""PyBullet, imported once for the whole project with its "pybullet build time" banner silenced (it is
printed on stderr at import; a worker process's banner would cut into the parent's progress bar).

Every module that talks to PyBullet imports it from here: ``from pipeline.core.bullet import pb``. The
planners (:mod:`pipeline.planning`) and learning's pure-numpy parts never do."""
from __future__ import annotations

from pipeline.core.quiet import fd_silenced

__all__ = ["pb", "closest_distance"]

with fd_silenced(2):
    import pybullet as pb


def closest_distance(body: int, others, max_m: float, client: int) -> float:
    """The smallest distance (m) from ``body`` to any of the bodies ``others`` where they stand now, capped
    at ``max_m`` (<= 0 when touching or penetrating). ``getClosestPoints`` ignores collision filters, so
    ``others`` names the bodies that count."""
    d = max_m
    for e in others:
        for cp in pb.getClosestPoints(body, e, max_m, physicsClientId=client):
            if cp[8] < d:
                d = cp[8]
    return d
