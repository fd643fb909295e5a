"""The orientation ("pose") constraint by Random Volume Descent (paper Section 4.1).

The demonstrated object orientations are expressed in a frame R_f; their roll, pitch, yaw span an
axis-aligned box. Starting from an arbitrary frame (the world's), small random rotations of R_f are kept
when the box's volume decreases, until T consecutive tries fail. Dimensions whose range exceeds alpha are
unbounded. Roll and yaw ranges are the shortest arcs covering the angles on the circle.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from mocap_io.transforms import make_pose, rotvec_to_matrix, rpy_from_entries
from pipeline.core.tsr import TSR

__all__ = ["RVDConfig", "angle_arc", "arc_widths", "euler_box", "rpy_box_widths", "euler_box_volumes",
           "random_volume_descent", "best_frame", "mean_rotation", "learn_pose_constraint"]


@dataclass(frozen=True)
class RVDConfig:
    """Paper defaults: T = 500 consecutive failures, alpha = pi/4."""

    max_failures: int = 500
    step_rad: float = 0.05  # standard deviation of the small random rotation per try
    alpha_rad: float = np.pi / 4
    n_starts: int = 6  # starting frames: world, mean and first orientation, random ones (best kept)
    start_failures: int = 100  # failures per start before the best start is refined with max_failures
    max_orientations: int = 100  # subsample for the search (the final box uses all)


def angle_arc(a: np.ndarray) -> tuple[float, float]:
    """Shortest arc [lo, hi] (hi - lo <= 2 pi) covering angles ``a`` on the circle."""
    s = np.sort(np.mod(np.asarray(a, dtype=float), 2 * np.pi))
    if len(s) == 1:
        return float(s[0]), float(s[0])
    gaps = np.diff(np.r_[s, s[0] + 2 * np.pi])
    k = int(np.argmax(gaps))
    lo = s[(k + 1) % len(s)]
    hi = max(lo + 2 * np.pi - gaps[k], lo)  # rounding can put hi a few ulp below lo for equal angles
    if lo > np.pi:
        lo, hi = lo - 2 * np.pi, hi - 2 * np.pi
    return float(lo), float(hi)


def euler_box(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of roll, pitch, yaw of rotations (N, 3, 3); roll and yaw as shortest arcs."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        e = Rotation.from_matrix(R).as_euler("xyz")
    lo, hi = np.empty(3), np.empty(3)
    for k in (0, 2):
        lo[k], hi[k] = angle_arc(e[:, k])
    lo[1], hi[1] = e[:, 1].min(), e[:, 1].max()
    return lo, hi


def arc_widths(a: np.ndarray) -> np.ndarray:
    """Widths of the shortest arcs covering each row of angles ``a`` (m, n) on the circle (m,): 2 pi minus
    the largest gap between sorted angles (the batched width of :func:`angle_arc`)."""
    s = np.sort(np.mod(a, 2 * np.pi), axis=1)
    gaps = np.diff(np.concatenate([s, s[:, :1] + 2 * np.pi], axis=1), axis=1)
    return 2 * np.pi - gaps.max(axis=1)


def rpy_box_widths(R_f: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(m, 3) widths of the roll-pitch-yaw box of rotations R (n, 3, 3) seen in each frame R_f (m, 3, 3):
    the shortest roll and yaw arcs and the pitch range.

    The angles are those of :func:`mocap_io.transforms.matrix_to_rpy` of R_f^T R, from the five entries
    they read (seven at the pitch singularity), all frames and rotations in one matrix product: RVD calls
    this on 32 frames at a time, and the (m, n) stack of 3 x 3 products took half of its time."""
    M = np.tensordot(R_f, R, axes=([1], [1]))  # (m, 3, n, 3): M[a, i, b, j] = (R_f[a]^T R[b])[i, j]
    roll, pitch, yaw = rpy_from_entries(M[:, 0, :, 0], M[:, 1, :, 0], M[:, 2, :, 0], M[:, 2, :, 1], M[:, 2, :, 2],
                                        M[:, 0, :, 1], M[:, 1, :, 1])
    arcs = arc_widths(np.concatenate([roll, yaw]))  # roll's and yaw's in one sort
    m = len(R_f)
    return np.stack([arcs[:m], np.ptp(pitch, axis=1), arcs[m:]], axis=1)


def euler_box_volumes(R_f: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Volumes of the roll-pitch-yaw boxes of rotations R (n, 3, 3) seen in each frame R_f (m, 3, 3)."""
    return np.prod(np.maximum(rpy_box_widths(R_f, R), 1e-9), axis=1)


def random_volume_descent(volumes_of, rng: np.random.Generator, cfg: RVDConfig = RVDConfig(),
                          R_init: np.ndarray | None = None, chunk: int = 32,
                          lead: int = 8) -> tuple[np.ndarray, float, int]:
    """Minimise the volume over frames R_f by accepting improving small random rotations; stop after
    ``cfg.max_failures`` consecutive failures (the paper's T). Returns (R_f, volume, tries).

    ``volumes_of(frames (m, 3, 3)) -> (m,)`` is evaluated on ``chunk`` candidates at a time: the first
    improving one is taken and the rest discarded, which is the sequential algorithm with the candidates
    that it would not have drawn thrown away. The first ``lead`` of a chunk are evaluated before the rest
    (``volumes_of`` must give each frame the same volume whatever the others: it is row-wise)."""
    R = np.eye(3) if R_init is None else np.asarray(R_init, dtype=float)
    v = float(volumes_of(R[None])[0])
    fails = tries = 0
    while fails < cfg.max_failures:
        c = min(chunk, cfg.max_failures - fails)
        cand = R @ rotvec_to_matrix(rng.normal(0.0, cfg.step_rad, (c, 3)))
        # the first few first: while the descent improves, most chunks have their first better frame
        # there (on hang_tire 81 % of the accepted ones within 8); the same frames, the same choice
        vc = volumes_of(cand[:lead])
        better = np.flatnonzero(vc < v)
        if not len(better) and c > lead:
            vc = np.r_[vc, volumes_of(cand[lead:])]
            better = np.flatnonzero(vc < v)
        if len(better):
            j = int(better[0])
            tries += j + 1
            R, v, fails = cand[j], float(vc[j]), 0
        else:
            tries += c
            fails += c
    return R, v, tries


def mean_rotation(R: np.ndarray) -> np.ndarray:
    """The mean of rotations (N, 3, 3): scipy's ``Rotation.mean`` (Markley et al. 2007, the rotation whose
    quaternion maximises the sum of squared dot products with theirs)."""
    return Rotation.from_matrix(R).mean().as_matrix()


def best_frame(R_obj: np.ndarray, volumes_of_frames, rng: np.random.Generator, cfg: RVDConfig) -> np.ndarray:
    """RVD from several starting frames (an arbitrary start can sit on the gimbal-lock plateau, where
    small rotations do not shrink the box); the best start is refined with the paper's T."""
    starts = [np.eye(3), mean_rotation(R_obj), R_obj[0]]
    starts += [Rotation.random(random_state=int(rng.integers(1 << 31))).as_matrix()
               for _ in range(max(0, cfg.n_starts - len(starts)))]
    quick = RVDConfig(cfg.start_failures, cfg.step_rad, cfg.alpha_rad)
    best = min((random_volume_descent(volumes_of_frames, rng, quick, R0) for R0 in starts[: max(cfg.n_starts, 1)]),
               key=lambda r: r[1])
    return random_volume_descent(volumes_of_frames, rng, cfg, best[0])[0]


def learn_pose_constraint(R_world_obj: np.ndarray, rng: np.random.Generator, cfg: RVDConfig = RVDConfig()) -> TSR:
    """World-frame orientation TSR from demonstrated orientations (N, 3, 3); translation unbounded."""
    R_world_obj = np.asarray(R_world_obj, dtype=float)
    sub = R_world_obj[np.linspace(0, len(R_world_obj) - 1, min(len(R_world_obj), cfg.max_orientations)).astype(int)]

    Rf = best_frame(sub, lambda F: euler_box_volumes(F, sub), rng, cfg)
    lo, hi = euler_box(np.einsum("ji,njk->nik", Rf, R_world_obj))
    B = np.array([[-np.inf, np.inf]] * 6)
    for k in range(3):
        if hi[k] - lo[k] <= cfg.alpha_rad:
            B[3 + k] = [lo[k], hi[k]]
    return TSR(make_pose(Rf), np.eye(4), B)
