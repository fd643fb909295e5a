"""PyBullet, imported once for the whole project with its "pybullet build time" banner silenced (it is
printed on stderr at import; a worker process's banner would cut into the parent's progress bar).

Every module that talks to PyBullet imports it from here: ``from pipeline.bullet import pb``. The
planners (:mod:`pipeline.planning`) and learning's pure-numpy parts never do."""
from __future__ import annotations

from ._quiet import fd_silenced

__all__ = ["pb"]

with fd_silenced(2):
    import pybullet as pb
