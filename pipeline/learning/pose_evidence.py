"""What supports each bound of the learned pose constraint: the geometry, or only the demonstrator's habit.

Random Volume Descent (Section 4.1) bounds every orientation angle the demonstration kept within alpha, so
one demonstration bounds a turn the task does not need as tightly as one the passage forbids (the paper's
Section 6: the wheel's turn about its axle). For each bounded angle this turns the object at the
demonstrated poses in the passage (the guided segments) a fixed ``probe_deg`` past each end of the bound,
the other angles and the position as demonstrated, and checks it against the scene. A bound past which
most such poses collide comes from the geometry; one past which they stay free, only from the way the
demonstrator held the object. ``report.html`` shows which is which; :mod:`pipeline.core.pose_scope` lets
a user keep the constraint only in the passage.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mocap_io.transforms import make_pose, matrix_to_rpy, rpy_to_matrix
from pipeline.core.tsr import TSR

__all__ = ["BoundEvidence", "EvidenceConfig", "pose_evidence", "narrow_mask"]

DIMS = ("roll", "pitch", "yaw")


@dataclass(frozen=True)
class EvidenceConfig:
    probe_deg: float = 10.0  # how far past a bound the object is turned (well past the planner's 1e-3 rad)
    max_poses: int = 40  # demonstrated passage poses probed, evenly spaced
    geometry_share: float = 0.5  # a bound is the geometry's when at least this share of the probes collide


@dataclass(frozen=True)
class BoundEvidence:
    """One bounded angle of the pose constraint (in its frame): its bounds (as wide as the demonstration's
    orientation varied in it), and the share of the probes past it that collide, at the passage's poses and
    at the others (None where there are none). ``source``: ``geometry`` (past it the object collides, in
    the passage and outside), ``passage`` (in the passage only: keep it there, ``--pose-constraint
    passage``) or ``habit`` (the object turns past it freely in the passage too)."""

    dim: str
    lo_deg: float
    hi_deg: float
    probe_deg: float
    n_probes: int
    passage_infeasible_share: float
    outside_infeasible_share: float | None
    source: str

    @property
    def width_deg(self) -> float:
        return self.hi_deg - self.lo_deg

    def as_dict(self) -> dict:
        return {k: (round(v, 4) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def narrow_mask(n: int, spans) -> np.ndarray:
    """(n,) True at the demonstrated poses of the guided segments, given as ``(start, end)`` spans."""
    m = np.zeros(n, dtype=bool)
    for s, e in spans:
        m[s:min(e, n)] = True
    return m


def _probe_poses(T_world_demo: np.ndarray, in_collision, mask: np.ndarray, max_poses: int) -> np.ndarray:
    """Indices of the collision-free demonstrated poses where ``mask`` holds, at most ``max_poses``,
    evenly spaced."""
    idx = np.flatnonzero(mask)
    idx = idx[np.linspace(0, len(idx) - 1, min(len(idx), 3 * max_poses)).astype(int)] if len(idx) else idx
    free = np.array([i for i in np.unique(idx) if not in_collision(T_world_demo[i])], dtype=int)
    return free[np.linspace(0, len(free) - 1, min(len(free), max_poses)).astype(int)] if len(free) else free


def _collide_share(in_collision, T_world_demo, rpy, R_f, probes, k: int, lo: float, hi: float, d: float):
    """(share of the turns of angle ``k`` to ``lo - d`` and ``hi + d`` at ``probes`` that collide, count)."""
    hits = 0
    for i in probes:
        for a in (lo - d, hi + d):
            r = rpy[i].copy()
            r[k] = a
            hits += bool(in_collision(make_pose(R_f @ rpy_to_matrix(r), T_world_demo[i, :3, 3])))
    n = 2 * len(probes)
    return (hits / n if n else None), n


def pose_evidence(in_collision, T_world_demo: np.ndarray, pose: TSR, narrow: np.ndarray,
                  cfg: EvidenceConfig = EvidenceConfig()) -> tuple[BoundEvidence, ...]:
    """The evidence for each bounded rotation of ``pose`` (a world-frame orientation TSR) from the
    demonstrated world poses (N, 4, 4); ``in_collision(T_world_obj) -> bool`` checks the object alone
    against the scene, ``narrow`` (N,) marks the passage's poses (all poses count as the passage's when
    none does)."""
    dims = [k for k in range(3) if np.isfinite(pose.Bw[3 + k]).all()]
    if not dims:
        return ()
    narrow = np.asarray(narrow, dtype=bool)
    if not narrow.any():
        narrow = np.ones(len(T_world_demo), dtype=bool)
    R_f = pose.T0_w[:3, :3]
    rpy = matrix_to_rpy(np.einsum("ji,njk->nik", R_f, T_world_demo[:, :3, :3]))
    inside = _probe_poses(T_world_demo, in_collision, narrow, cfg.max_poses)
    outside = _probe_poses(T_world_demo, in_collision, ~narrow, cfg.max_poses)
    d = np.radians(cfg.probe_deg)
    out = []
    for k in dims:
        lo, hi = (float(v) for v in pose.Bw[3 + k])
        s_in, n_in = _collide_share(in_collision, T_world_demo, rpy, R_f, inside, k, lo, hi, d)
        s_out, n_out = _collide_share(in_collision, T_world_demo, rpy, R_f, outside, k, lo, hi, d)
        geo_in = s_in is not None and s_in >= cfg.geometry_share
        geo_out = s_out is not None and s_out >= cfg.geometry_share
        source = "habit" if not geo_in else ("geometry" if geo_out or s_out is None else "passage")
        out.append(BoundEvidence(DIMS[k], float(np.degrees(lo)), float(np.degrees(hi)), cfg.probe_deg, n_in + n_out,
                                 0.0 if s_in is None else float(s_in), None if s_out is None else float(s_out),
                                 source))
    return tuple(out)
