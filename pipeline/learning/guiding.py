"""Guiding constraints: one Task Space Region per segment (paper Section 4.4), in the reference frame.

Per segment: unbounded when its feasible ratio exceeds 1 - epsilon. Otherwise the core TSR is the smallest
box containing the segment's demonstrated poses (or, where a pose collides, its nearest feasible connected
sample), in a frame chosen by Random Volume Descent on the core box's volume; the feasible TSR is the box of
the core and the segment's feasible connected samples; the connected sample farthest from the core is
deleted and the box recomputed until more than ``inside_ratio`` of all samples inside it are feasible
connected, or until it equals the core.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import make_pose, matrix_to_rpy
from pipeline.learning.pose_constraint import RVDConfig, angle_arc, best_frame, rpy_box_widths
from pipeline.core.tsr import TSR

__all__ = ["GuidingConfig", "frame_coordinates", "core_box_volumes", "shrink_to_feasible", "guiding_tsr"]


@dataclass(frozen=True)
class GuidingConfig:
    epsilon: float = 0.05
    inside_ratio: float = 0.5
    rvd: RVDConfig = RVDConfig()
    max_core_poses: int = 60  # subsample for the frame search
    full_turn_rad: float = 1.5 * np.pi  # rotational ranges wider than this are unbounded


def frame_coordinates(T: np.ndarray, R_f: np.ndarray, origin: np.ndarray, arc_lo: np.ndarray | None = None) -> np.ndarray:
    """6-D coordinates (x, y, z, roll, pitch, yaw) of poses (N, 4, 4) in the frame (R_f, origin); roll and
    yaw unwrapped to [arc_lo, arc_lo + 2 pi) when ``arc_lo`` (3,) is given."""
    p = (T[:, :3, 3] - origin) @ R_f
    a = matrix_to_rpy(np.einsum("ji,njk->nik", R_f, T[:, :3, :3]))
    if arc_lo is not None:
        for k in (0, 2):
            a[:, k] = arc_lo[k] + np.mod(a[:, k] - arc_lo[k], 2 * np.pi)
    return np.c_[p, a]


def core_box_volumes(R_f: np.ndarray, T: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """6-D box volumes (m,) of poses T (n, 4, 4) in each frame (R_f[j], origin), R_f (m, 3, 3): position
    extents times the roll and yaw arc widths and the pitch range (the quantity RVD minimises)."""
    p = np.tensordot(T[:, :3, 3] - origin, R_f, axes=([1], [1]))  # (n, m, 3): one matrix product
    ext = np.concatenate([np.ptp(p, axis=0), rpy_box_widths(R_f, T[:, :3, :3])], axis=1)
    return np.prod(np.maximum(ext, 1e-6), axis=1)


def _box(C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return C.min(axis=0), C.max(axis=0)


def shrink_to_feasible(Ccore: np.ndarray, Cc: np.ndarray, Cs: np.ndarray, inside_ratio: float,
                       tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """The feasible box (lo, hi) from 6-D coordinates of the core poses (M, 6), the connected samples
    (K, 6) and all samples (S, 6): the box of the core and the connected samples, with the connected sample
    farthest from the core box deleted and the box recomputed until more than ``inside_ratio`` of the
    samples inside it (within ``tol``) are kept connected ones, or until it is the core box.

    The deletions follow a fixed order, so the box after t deletions is the core box widened by the
    connected samples from the t-th on (a running min and max from the far end), the boxes shrink with t,
    and a sample inside the t-th box is inside every earlier one: each sample's last box is found by a
    binary search per coordinate, and the first t that stops the loop is read off the counts. The box is the
    one the deletion loop stops at, for O((K + S) log K) instead of a pass over all samples per deletion
    (the cup's 468 deletions took 0.3 s)."""
    clo, chi = _box(Ccore)
    K = len(Cc)
    # connected samples in order of their distance from the core box (farthest are deleted first)
    dcore = np.linalg.norm(np.maximum(clo - Cc, 0.0) + np.maximum(Cc - chi, 0.0), axis=1) if K else np.zeros(0)
    C = Cc[np.argsort(-dcore, kind="stable")]
    # box t (t = 0..K deleted): the core and C[t:]
    lo = np.minimum(clo, np.r_[np.minimum.accumulate(C[::-1], axis=0)[::-1], np.full((1, 6), np.inf)])
    hi = np.maximum(chi, np.r_[np.maximum.accumulate(C[::-1], axis=0)[::-1], np.full((1, 6), -np.inf)])
    # the number of boxes t (from 0) that hold each sample, per coordinate: lo[t] - tol rises with t and
    # hi[t] + tol falls
    n_in = np.full(len(Cs), K + 1)
    for d in range(6):
        n_in = np.minimum(n_in, np.searchsorted(lo[:, d] - tol, Cs[:, d], side="right"))
        n_in = np.minimum(n_in, np.searchsorted(-(hi[:, d] + tol), -Cs[:, d], side="right"))
    inside = np.cumsum(np.bincount(n_in, minlength=K + 2)[::-1])[::-1][1:]  # samples in box t, t = 0..K
    t = np.arange(K + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_ok = (K - t) / inside > inside_ratio
    stop = (np.isclose(lo, clo).all(axis=1) & np.isclose(hi, chi).all(axis=1)) | (inside == 0) | ratio_ok
    stop[K] = True  # nothing left to delete
    k = int(np.argmax(stop))
    return lo[k], hi[k]


def guiding_tsr(core: np.ndarray, connected: np.ndarray, samples: np.ndarray, rng: np.random.Generator,
                cfg: GuidingConfig = GuidingConfig()) -> TSR:
    """The feasible TSR of one segment from its core poses (M, 4, 4), its feasible connected samples
    (K, 4, 4) and all its samples (S, 4, 4), all in the reference frame."""
    origin = core[:, :3, 3].mean(axis=0)
    sub = core[np.linspace(0, len(core) - 1, min(len(core), cfg.max_core_poses)).astype(int)]

    R_f = best_frame(sub[:, :3, :3], lambda F: core_box_volumes(F, sub, origin), rng, cfg.rvd)
    Ccore0 = frame_coordinates(core, R_f, origin)
    # roll and yaw are unwrapped to within pi of the middle of the core's arc: samples a little beyond
    # either end of the core then stay next to it (unwrapping from the arc's lower end put those just
    # below it near +2 pi, and the box of core and samples went round the whole circle: unbounded)
    mid = [0.5 * sum(angle_arc(Ccore0[:, k])) for k in (3, 5)]
    arc_lo = np.array([mid[0] - np.pi, 0.0, mid[1] - np.pi])
    Ccore = frame_coordinates(core, R_f, origin, arc_lo)
    Cc = frame_coordinates(connected, R_f, origin, arc_lo) if len(connected) else np.zeros((0, 6))
    Cs = frame_coordinates(samples, R_f, origin, arc_lo) if len(samples) else np.zeros((0, 6))
    lo, hi = shrink_to_feasible(Ccore, Cc, Cs, cfg.inside_ratio)
    B = np.c_[lo, hi]
    # a rotation that nearly goes round (the spinning nut) is free: the arcs of a sampled spin never
    # quite close, and a few missing degrees would only block the planner
    for k in range(3, 6):
        if hi[k] - lo[k] > cfg.full_turn_rad:
            B[k] = [-np.inf, np.inf]
    return TSR(make_pose(R_f, origin), np.eye(4), B)
