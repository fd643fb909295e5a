"""Task Space Regions (Berenson, Srinivasa & Kuffner, IJRR 2011).

A TSR is ``(T0_w, Tw_e, Bw)``: the TSR frame w in the reference frame, the offset of the end-effector
(here: the object) frame e from w, and 6x2 bounds ``Bw`` on (x, y, z, roll, pitch, yaw) of
``T_w_e' = inv(T0_w) @ T @ inv(Tw_e)``, with rpy as in :mod:`mocap_io.transforms`
(``R = Rz(yaw) Ry(pitch) Rx(roll)``). Bounds may be +-inf; a rotational range of 2 pi or more is
unbounded. Angles are compared modulo 2 pi, and of the two equivalent rpy triples (and the one-parameter
family at pitch = +-pi/2) the one closest to the bounds is used.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mocap_io.transforms import RPY_LOCK_SIN, inv_pose, make_pose, matrix_to_rpy, rotvec_to_matrix, rpy_to_matrix

__all__ = ["TSR", "TSRSet", "tsr_to_dict", "tsr_from_dict", "angle_interval_displacement"]

TWO_PI = 2.0 * np.pi
#: within this of pitch = +-pi/2, the closest rpy triple is searched along the family that the rotation leaves
#: undefined there (yaw -/+ roll), not only between the two principal triples
PITCH_BAND_RAD = 1e-6


def angle_interval_displacement(a: float, lo: float, hi: float) -> float:
    """Signed distance of angle ``a`` (mod 2 pi) from [lo, hi]: 0 inside, < 0 below lo, > 0 above hi."""
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo >= TWO_PI:
        return 0.0
    return _interval_displacement(a, lo, hi)


def _interval_displacement(a: float, lo: float, hi: float) -> float:
    """:func:`angle_interval_displacement` for finite bounds less than a turn apart, without the checks (the
    scalar path of :meth:`TSR.displacement`, which the planner calls ~10^5 times a plan)."""
    ap = lo + ((a - lo) % TWO_PI)  # in [lo, lo + 2 pi)
    if ap <= hi:
        return 0.0
    above, below = ap - hi, lo + TWO_PI - ap
    return above if above <= below else -below


def _axis_angle_matrices(u: np.ndarray, ang: np.ndarray) -> np.ndarray:
    return rotvec_to_matrix(u * ang[:, None]).reshape(-1, 3, 3)


def _rot_displacement(rpy: np.ndarray, B: np.ndarray) -> np.ndarray:
    return np.array([angle_interval_displacement(rpy[k], B[3 + k, 0], B[3 + k, 1]) for k in range(3)])


def _rot_bounds(B: np.ndarray) -> tuple:
    """Per rotation dimension of bounds ``B`` (6, 2): (lo, hi) as Python floats, or None where unbounded."""
    return tuple((float(B[3 + k, 0]), float(B[3 + k, 1]))
                 if np.isfinite(B[3 + k]).all() and B[3 + k, 1] - B[3 + k, 0] < TWO_PI else None for k in range(3))


def _closest_principal(m: list, rb: tuple):
    """:func:`closest_rpy` for a rotation given as nested lists ``m`` (3x3 at least) and bounds ``rb``
    (:func:`_rot_bounds`), on Python floats; None near the pitch singularity (the caller takes
    :func:`closest_rpy`'s general path there). Of two equally near triples, the first."""
    s = -m[2][0]
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    p = math.asin(s)
    if abs(s) >= RPY_LOCK_SIN or abs(abs(p) - np.pi / 2) < PITCH_BAND_RAD:
        return None
    r, y = math.atan2(m[2][1], m[2][2]), math.atan2(m[1][0], m[0][0])
    best, best_d, best_n = None, None, 0.0
    for c in ((r, p, y), (r + np.pi, np.pi - p, y + np.pi)):
        dc = [0.0 if b is None else _interval_displacement(c[k], b[0], b[1]) for k, b in enumerate(rb)]
        n = dc[0] * dc[0] + dc[1] * dc[1] + dc[2] * dc[2]
        if best is None or n < best_n:
            best, best_d, best_n = c, dc, n
    return best, best_d


def closest_rpy(R: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rpy triple of R closest to the bounds ``B`` (6, 2), its rotational displacement (3,)).
    ``rpy - displacement`` is R moved onto its nearest bounds (modulo 2 pi)."""
    fast = _closest_principal(np.asarray(R, dtype=float).tolist(), _rot_bounds(B))
    if fast is not None:
        return np.array(fast[0]), np.array(fast[1])
    r, p, y = matrix_to_rpy(R)
    cands = [np.array([r, p, y]), np.array([r + np.pi, np.pi - p, y + np.pi])]
    if abs(abs(p) - np.pi / 2) < PITCH_BAND_RAD:  # near gimbal lock: search the family yaw -/+ roll
        s = 1.0 if p > 0 else -1.0
        c = y - s * r  # at pitch = +pi/2, R depends on yaw - roll; at -pi/2 on yaw + roll
        rl, rh = B[3]
        yl, yh = B[5]
        rolls = [r]
        for v in (rl, rh, (yl - c) * s, (yh - c) * s):
            if np.isfinite(v):
                rolls.append(v)
        cands += [np.array([rr, p, c + s * rr]) for rr in rolls]
    ds = [_rot_displacement(c, B) for c in cands]
    k = min(range(len(ds)), key=lambda i: float(np.dot(ds[i], ds[i])))
    return cands[k], ds[k]


@dataclass(frozen=True)
class TSR:
    """A Task Space Region. ``T0_w``, ``Tw_e``: 4x4 poses; ``Bw``: (6, 2) bounds in metres and radians."""

    T0_w: np.ndarray = field(default_factory=lambda: np.eye(4))
    Tw_e: np.ndarray = field(default_factory=lambda: np.eye(4))
    Bw: np.ndarray = field(default_factory=lambda: np.zeros((6, 2)))

    def __post_init__(self) -> None:
        B = np.array(self.Bw, dtype=float)
        if B.shape != (6, 2):
            raise ValueError(f"Bw must be 6x2, got {B.shape}")
        if np.any(B[:, 0] > B[:, 1]):
            raise ValueError(f"Bw lower bounds above upper bounds: {B.tolist()}")
        B[3:][B[3:, 1] - B[3:, 0] >= TWO_PI] = [-np.inf, np.inf]  # a full turn or more: unbounded
        object.__setattr__(self, "Bw", B)
        object.__setattr__(self, "T0_w", np.array(self.T0_w, dtype=float))
        object.__setattr__(self, "Tw_e", np.array(self.Tw_e, dtype=float))
        object.__setattr__(self, "_T0_w_inv", inv_pose(self.T0_w))
        object.__setattr__(self, "_Tw_e_inv", inv_pose(self.Tw_e))
        # bounded rotation dimensions (a full turn was made unbounded above), and how far a bounded pitch
        # box lies inside (-pi/2, pi/2) (-inf when pitch is unbounded)
        dims = tuple(k for k in range(3) if np.isfinite(B[3 + k]).all())
        object.__setattr__(self, "_rot_dims", dims)
        # the bounds as Python floats, for the scalar displacement: (lo, hi) per translation (+-inf kept)
        # and per bounded rotation dimension (None where unbounded)
        object.__setattr__(self, "_lin_bounds", tuple((float(B[k, 0]), float(B[k, 1])) for k in range(3)))
        object.__setattr__(self, "_rot_bounds", _rot_bounds(B))
        object.__setattr__(self, "_pitch_inside", float(min(np.pi / 2 - B[4, 1], B[4, 0] + np.pi / 2))
                           if 1 in dims else -np.inf)

    # ----------------------------------------------------------------- queries
    def to_w(self, T: np.ndarray) -> np.ndarray:
        """``T_w_e'``: the pose in TSR coordinates whose 6 components the bounds constrain."""
        return self._T0_w_inv @ T @ self._Tw_e_inv

    def displacement(self, T: np.ndarray) -> np.ndarray:
        """6-vector from the TSR to pose ``T`` (0 on the dimensions where T is within bounds).

        Scalar code on Python floats (math, not numpy, per component: ~6x faster on one pose); the pitch
        singularity takes :func:`closest_rpy`. Equal to it up to the order of a three-term sum that picks
        between two equally near rpy triples."""
        m = (self._T0_w_inv @ np.asarray(T, dtype=float) @ self._Tw_e_inv).tolist()
        d = [0.0] * 6
        for k, (lo, hi) in enumerate(self._lin_bounds):
            v = m[k][3]
            d[k] = v - lo if v < lo else (v - hi if v > hi else 0.0)
        rb = self._rot_bounds
        if rb == (None, None, None):
            return np.array(d)
        fast = _closest_principal(m, rb)
        if fast is None:  # the pitch singularity
            d[3:] = closest_rpy(np.array(m)[:3, :3], self.Bw)[1].tolist()
            return np.array(d)
        d[3:] = fast[1]
        return np.array(d)

    def extended_to(self, T: np.ndarray, margin_m: float = 1e-4, margin_rad: float = 1e-3) -> "TSR":
        """The TSR with each bound that ``T`` lies beyond moved just past it (by the margin): the smallest
        widening, dimension by dimension, that contains the pose. Rotation bounds move on the rpy triple
        of ``T`` nearest the bounds (wrap-around and the pitch singularity as :meth:`displacement`)."""
        d = self.displacement(T)
        if not np.any(d):
            return self
        B = self.Bw.copy()
        m = np.r_[[margin_m] * 3, [margin_rad] * 3]
        for k in range(6):
            if d[k] < 0:
                B[k, 0] += d[k] - m[k]
            elif d[k] > 0:
                B[k, 1] += d[k] + m[k]
        if B[4, 0] < -np.pi / 2 or B[4, 1] > np.pi / 2:  # pitch cannot grow past +-90 degrees
            B[4] = [max(B[4, 0], -np.pi / 2), min(B[4, 1], np.pi / 2)]
        return TSR(self.T0_w, self.Tw_e, B)

    def contains_many(self, T: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """Vectorised :meth:`contains` for poses (N, 4, 4); rows near the pitch singularity take the exact
        scalar path."""
        T = np.asarray(T, dtype=float)
        Tw = self._T0_w_inv @ T @ self._Tw_e_inv
        B = self.Bw
        p = Tw[:, :3, 3]
        dp = np.where(p < B[:3, 0], p - B[:3, 0], np.where(p > B[:3, 1], p - B[:3, 1], 0.0))
        d2 = np.sum(dp * dp, axis=1)
        if np.all(np.isinf(B[3:])):
            return d2 <= tol * tol
        return self._rotations_ok(Tw[:, :3, :3], d2, tol, lambda i: T[i])

    def contains_rotations(self, R: np.ndarray, tol: float = 1e-6, left: np.ndarray | None = None) -> np.ndarray:
        """:meth:`contains_many` for orientations (N, 3, 3) alone (``left @ R`` when ``left`` (3, 3) is
        given), for a TSR whose translation is unbounded (the pose constraint): skips building and
        transforming full poses."""
        if np.any(np.isfinite(self.Bw[:3])):
            raise ValueError("contains_rotations needs a TSR with unbounded translation")
        R = np.asarray(R, dtype=float)
        if np.all(np.isinf(self.Bw[3:])):
            return np.ones(len(R), dtype=bool)
        A = self._T0_w_inv[:3, :3] if left is None else self._T0_w_inv[:3, :3] @ left
        Rw = A @ R
        E = self._Tw_e_inv[:3, :3]
        if not np.array_equal(E, np.eye(3)):
            Rw = Rw @ E

        def pose(i):
            T = np.eye(4)
            T[:3, :3] = R[i] if left is None else left @ R[i]
            return T

        return self._rotations_ok(Rw, np.zeros(len(R)), tol, pose)

    def contains_axis_angle(self, u: np.ndarray, ang: np.ndarray, tol: float = 1e-6,
                            left: np.ndarray | None = None) -> np.ndarray:
        """:meth:`contains_rotations` for rotations given as unit axes u (N, 3) and angles ang (N,) rad,
        R = left @ Rot(u, ang), without building matrices where that is exact: with a bounded pitch box
        inside (-pi/2, pi/2) by more than tol only the principal rpy triple can be within tol (see
        :meth:`_rotations_ok`), and its angles need one row and one column of the rotation in TSR
        coordinates (Rodrigues on vectors). Elsewhere it builds the matrices. Agrees with
        :meth:`contains_rotations` up to rounding of the angles (~1e-16 rad)."""
        if np.any(np.isfinite(self.Bw[:3])):
            raise ValueError("contains_axis_angle needs a TSR with unbounded translation")
        u, ang = np.asarray(u, dtype=float), np.asarray(ang, dtype=float)
        dims = self._rot_dims
        if not dims:
            return np.ones(len(u), dtype=bool)
        if self._pitch_inside <= tol:
            return self.contains_rotations(_axis_angle_matrices(u, ang), tol, left)
        A = (self._T0_w_inv[:3, :3] if left is None else self._T0_w_inv[:3, :3] @ left).tolist()
        E = self._Tw_e_inv[:3, :3].tolist()
        c, s = np.cos(ang), np.sin(ang)
        ux, uy, uz = u[:, 0], u[:, 1], u[:, 2]

        def rot(v, sg):  # Rot(u, ang) @ v (sg = +1) or its transpose @ v (sg = -1), Rodrigues
            d = (1.0 - c) * (ux * v[0] + uy * v[1] + uz * v[2])
            ss = s if sg > 0 else -s
            return (c * v[0] + ss * (uy * v[2] - uz * v[1]) + d * ux,
                    c * v[1] + ss * (uz * v[0] - ux * v[2]) + d * uy,
                    c * v[2] + ss * (ux * v[1] - uy * v[0]) + d * uz)

        r = rot(A[2], -1)  # the third row of A R E is (R^T A[2])^T E
        m2 = r if E == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] else \
            [r[0] * E[0][j] + r[1] * E[1][j] + r[2] * E[2][j] for j in range(3)]
        d2 = None
        for k in dims:
            if k == 0:
                a = np.arctan2(m2[1], m2[2])
            elif k == 1:
                a = np.arcsin(np.minimum(np.maximum(-m2[0], -1.0), 1.0))
            else:  # the first column of A R E is A (R E[:, 0])
                w = rot([E[0][0], E[1][0], E[2][0]], 1)
                a = np.arctan2(A[1][0] * w[0] + A[1][1] * w[1] + A[1][2] * w[2],
                               A[0][0] * w[0] + A[0][1] * w[1] + A[0][2] * w[2])
            lo, hi = float(self.Bw[3 + k, 0]), float(self.Bw[3 + k, 1])
            ap = np.mod(a - lo, TWO_PI)  # in [0, 2 pi) above lo
            dk = np.minimum(np.maximum(ap - (hi - lo), 0.0), TWO_PI - ap)
            d2 = dk * dk if d2 is None else d2 + dk * dk
        return d2 <= tol * tol

    def _rotations_ok(self, R: np.ndarray, d2: np.ndarray, tol: float, pose_of) -> np.ndarray:
        """d2 (squared translation displacement) plus the rotation's, for R (N, 3, 3) in TSR coordinates,
        against tol; rows near the pitch singularity are decided by the scalar path on ``pose_of(i)``."""
        B = self.Bw
        dims = self._rot_dims

        def rot_d2(a):
            out = np.zeros(len(a))
            for k in dims:
                lo, hi = B[3 + k]
                ap = lo + np.mod(a[:, k] - lo, TWO_PI)
                above, below = ap - hi, lo + TWO_PI - ap
                dk = np.where(ap <= hi, 0.0, np.minimum(above, below))
                out += dk * dk
            return out

        if self._pitch_inside > tol:
            # the alternative triple's pitch (pi - pitch) lies outside a pitch box inside (-pi/2, pi/2)
            # by more than tol, so only the principal triple can be within tol: a row with one angle more
            # than tol outside its bounds is out; the others (few, for a tight box) get the exact sum
            ang = {0: lambda M: np.arctan2(M[:, 2, 1], M[:, 2, 2]),
                   1: lambda M: np.arcsin(np.clip(-M[:, 2, 0], -1.0, 1.0)),
                   2: lambda M: np.arctan2(M[:, 1, 0], M[:, 0, 0])}
            cand = d2 <= tol * tol
            for k in sorted(dims, key=lambda k: k != 1):  # pitch first: no wrap-around to handle
                idx = np.flatnonzero(cand)
                if not len(idx):
                    break
                lo, hi = B[3 + k]
                ap = lo + np.mod(ang[k](R[idx]) - lo, TWO_PI)
                cand[idx] = (ap <= hi + tol) | (ap >= lo + TWO_PI - tol)
            idx = np.flatnonzero(cand)
            ok = np.zeros(len(R), dtype=bool)
            if len(idx):
                ok[idx] = d2[idx] + rot_d2(matrix_to_rpy(R[idx])) <= tol * tol
        else:
            rpy = matrix_to_rpy(R)
            alt = rpy + [np.pi, 0.0, np.pi]
            alt[:, 1] = np.pi - rpy[:, 1]
            ok = d2 + np.minimum(rot_d2(rpy), rot_d2(alt)) <= tol * tol
        near_lock = np.abs(np.abs(R[:, 2, 0]) - 1.0) < 1e-6
        for i in np.flatnonzero(near_lock):
            ok[i] = self.contains(pose_of(i), tol)
        return ok

    def distance(self, T: np.ndarray) -> float:
        """Euclidean norm of the displacement (metres and radians together, as in the IJRR paper)."""
        return math.sqrt(sum(x * x for x in self.displacement(T).tolist()))

    def contains(self, T: np.ndarray, tol: float = 1e-6) -> bool:
        return self.distance(T) <= tol

    def sample(self, rng: np.random.Generator, inf_translation_m: float | None = None) -> np.ndarray:
        """A pose uniform in the bounds (rpy uniform in its box). Unbounded rotations are sampled over
        the full circle; unbounded translations need ``inf_translation_m`` (a half-width around 0)."""
        B = self.Bw.copy()
        for k in range(3):
            if np.isinf(B[k]).any():
                if inf_translation_m is None:
                    raise ValueError("this TSR has unbounded translation: pass inf_translation_m to sample it")
                B[k] = np.where(np.isinf(B[k]), np.sign(B[k]) * inf_translation_m, B[k])
        for k in range(3, 6):
            if np.isinf(B[k]).any():
                B[k] = [-np.pi, np.pi]
        v = rng.uniform(B[:, 0], B[:, 1])
        return self.T0_w @ make_pose(rpy_to_matrix(v[3:]), v[:3]) @ self.Tw_e

    def volume(self) -> float:
        """Product of the ranges (inf if any is unbounded, also beside a zero range: not nan)."""
        w = self.Bw[:, 1] - self.Bw[:, 0]
        return math.inf if np.isinf(w).any() else float(np.prod(w))

    def in_frame(self, T_new_old: np.ndarray) -> "TSR":
        """The same region expressed in another reference frame: ``T0_w`` becomes ``T_new_old @ T0_w``."""
        return TSR(np.asarray(T_new_old) @ self.T0_w, self.Tw_e, self.Bw)

    # ----------------------------------------------------------------- I/O
    def to_dict(self) -> dict:
        return tsr_to_dict(self)

    @staticmethod
    def from_dict(d: dict) -> "TSR":
        return tsr_from_dict(d)


def _finite_or_none(x: float):
    return None if not np.isfinite(x) else float(x)


def tsr_to_dict(t: TSR) -> dict:
    """JSON-able dict ``{"T0_w": 4x4, "Tw_e": 4x4, "Bw": 6x2}``; +-inf is written as null."""
    return {"T0_w": t.T0_w.tolist(), "Tw_e": t.Tw_e.tolist(),
            "Bw": [[_finite_or_none(lo), _finite_or_none(hi)] for lo, hi in t.Bw]}


def tsr_from_dict(d: dict) -> TSR:
    B = np.array([[-np.inf if lo is None else lo, np.inf if hi is None else hi] for lo, hi in d["Bw"]], dtype=float)
    return TSR(np.array(d["T0_w"], dtype=float), np.array(d["Tw_e"], dtype=float), B)


@dataclass(frozen=True)
class TSRSet:
    """A union of TSRs: distance is the minimum over members, sampling picks a member at random
    (weighted by finite volume when all members are bounded, else uniformly)."""

    members: tuple

    def displacement(self, T: np.ndarray) -> np.ndarray:
        ds = [m.displacement(T) for m in self.members]
        return min(ds, key=lambda d: float(np.dot(d, d)))

    def distance(self, T: np.ndarray) -> float:
        return min(m.distance(T) for m in self.members)

    def contains(self, T: np.ndarray, tol: float = 1e-6) -> bool:
        return self.distance(T) <= tol

    def sample(self, rng: np.random.Generator, inf_translation_m: float | None = None) -> np.ndarray:
        vols = np.array([m.volume() for m in self.members])
        if np.all(np.isfinite(vols)) and vols.sum() > 0:
            k = int(rng.choice(len(vols), p=vols / vols.sum()))
        else:
            k = int(rng.integers(len(self.members)))
        return self.members[k].sample(rng, inf_translation_m)

