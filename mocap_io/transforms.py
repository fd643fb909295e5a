"""Pose and rotation conversions: the one module where quaternions meet matrices.

Conventions: poses are 4x4 float64 homogeneous matrices ``T_a_b`` (frame b in
frame a); quaternions are scalar-last ``xyzw`` (PyBullet, scipy) and appear only at the edges.
Roll-pitch-yaw (``rpy``) is the TSR convention of Berenson et al. (IJRR 2011):
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (extrinsic x-y-z).
All functions accept a single item or a leading batch dimension.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "quat_to_matrix", "matrix_to_quat", "pose_from_pq", "pq_from_pose", "make_pose", "inv_pose",
    "rpy_to_matrix", "matrix_to_rpy", "axis_angle_matrix", "rotvec_to_matrix", "matrix_to_rotvec",
    "quat_continuous", "quat_premultiply", "quat_mul_scalar", "linear_columns", "R_ZUP_FROM_YUP", "translation", "rotation_angle",
    "wrap_to_pi", "wrap_near", "axis_angle_matrices", "rpy_from_entries", "RPY_LOCK_SIN",
]

#: Rotation taking Y-up coordinates (Motive's default world) to our Z-up world: +90 deg about x.
#: It maps the Y-up "up" axis (0,1,0) onto (0,0,1) and keeps the frame right-handed.
R_ZUP_FROM_YUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


# Single rotations take plain-float fast paths (scipy's Rotation costs ~100 us per call, more than a
# PyBullet collision query); batches go through scipy.

def _quat_to_matrix_1(q) -> np.ndarray:
    x, y, z, w = (float(v) for v in q)
    n = x * x + y * y + z * z + w * w
    if not n > 1e-12 or not np.isfinite(n):
        raise ValueError(f"quaternion {q!r} has no rotation (norm 0 or not finite)")
    s = 2.0 / n
    return np.array([[1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
                     [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
                     [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)]])


def _matrix_to_quat_1(R) -> np.ndarray:
    """Shepperd's method; w >= 0."""
    m00, m01, m02 = float(R[0, 0]), float(R[0, 1]), float(R[0, 2])
    m10, m11, m12 = float(R[1, 0]), float(R[1, 1]), float(R[1, 2])
    m20, m21, m22 = float(R[2, 0]), float(R[2, 1]), float(R[2, 2])
    tr = m00 + m11 + m22
    if tr > 0:
        S = (tr + 1.0) ** 0.5 * 2
        w, x, y, z = 0.25 * S, (m21 - m12) / S, (m02 - m20) / S, (m10 - m01) / S
    elif m00 > m11 and m00 > m22:
        S = (1.0 + m00 - m11 - m22) ** 0.5 * 2
        w, x, y, z = (m21 - m12) / S, 0.25 * S, (m01 + m10) / S, (m02 + m20) / S
    elif m11 > m22:
        S = (1.0 + m11 - m00 - m22) ** 0.5 * 2
        w, x, y, z = (m02 - m20) / S, (m01 + m10) / S, 0.25 * S, (m12 + m21) / S
    else:
        S = (1.0 + m22 - m00 - m11) ** 0.5 * 2
        w, x, y, z = (m10 - m01) / S, (m02 + m20) / S, (m12 + m21) / S, 0.25 * S
    q = np.array([x, y, z, w])
    q /= np.sqrt(x * x + y * y + z * z + w * w)
    return -q if w < 0 else q


def _rotvec_to_matrix_1(rv) -> np.ndarray:
    x, y, z = float(rv[0]), float(rv[1]), float(rv[2])
    th = (x * x + y * y + z * z) ** 0.5
    if th < 1e-12:
        return np.array([[1.0, -z, y], [z, 1.0, -x], [-y, x, 1.0]])
    kx, ky, kz = x / th, y / th, z / th
    c, s_ = np.cos(th), np.sin(th)
    C = 1.0 - c
    return np.array([[c + kx * kx * C, kx * ky * C - kz * s_, kx * kz * C + ky * s_],
                     [ky * kx * C + kz * s_, c + ky * ky * C, ky * kz * C - kx * s_],
                     [kz * kx * C - ky * s_, kz * ky * C + kx * s_, c + kz * kz * C]])


def _matrix_to_rotvec_1(R) -> np.ndarray:
    c = (float(R[0, 0]) + float(R[1, 1]) + float(R[2, 2]) - 1.0) / 2.0
    c = min(1.0, max(-1.0, c))
    th = np.arccos(c)
    v = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]], dtype=float)
    if th < 1e-6:
        return 0.5 * v
    if th < np.pi - 1e-3:
        return v * (th / (2.0 * np.sin(th)))
    return Rotation.from_matrix(np.asarray(R, dtype=float)).as_rotvec()  # near pi: the robust general path


def _matrices_to_quats(R: np.ndarray) -> np.ndarray:
    """Vectorised Shepperd: (N, 3, 3) -> (N, 4) xyzw, w >= 0 (numpy only; scipy costs ~0.3 ms a call)."""
    m = R
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    q = np.empty((len(m), 4))
    d = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    k = np.argmax(d, axis=1)
    for case in range(4):
        i = np.flatnonzero(k == case)
        if not len(i):
            continue
        a = m[i]
        if case == 0:
            S = np.sqrt(np.maximum(tr[i] + 1.0, 0.0)) * 2
            q[i] = np.stack([(a[:, 2, 1] - a[:, 1, 2]) / S, (a[:, 0, 2] - a[:, 2, 0]) / S, (a[:, 1, 0] - a[:, 0, 1]) / S,
                             0.25 * S], axis=1)
        elif case == 1:
            S = np.sqrt(np.maximum(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2], 0.0)) * 2
            q[i] = np.stack([0.25 * S, (a[:, 0, 1] + a[:, 1, 0]) / S, (a[:, 0, 2] + a[:, 2, 0]) / S,
                             (a[:, 2, 1] - a[:, 1, 2]) / S], axis=1)
        elif case == 2:
            S = np.sqrt(np.maximum(1.0 + a[:, 1, 1] - a[:, 0, 0] - a[:, 2, 2], 0.0)) * 2
            q[i] = np.stack([(a[:, 0, 1] + a[:, 1, 0]) / S, 0.25 * S, (a[:, 1, 2] + a[:, 2, 1]) / S,
                             (a[:, 0, 2] - a[:, 2, 0]) / S], axis=1)
        else:
            S = np.sqrt(np.maximum(1.0 + a[:, 2, 2] - a[:, 0, 0] - a[:, 1, 1], 0.0)) * 2
            q[i] = np.stack([(a[:, 0, 2] + a[:, 2, 0]) / S, (a[:, 1, 2] + a[:, 2, 1]) / S, 0.25 * S,
                             (a[:, 1, 0] - a[:, 0, 1]) / S], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 3] < 0] *= -1.0
    return q


def wrap_to_pi(a):
    """Angles (radians, any shape) wrapped into [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def wrap_near(a, ref):
    """Angles ``a`` moved by whole turns into [ref - pi, ref + pi) (continuous joints next to a reference)."""
    return ref + (a - ref + np.pi) % (2 * np.pi) - np.pi


def axis_angle_matrices(u: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rodrigues, vectorised: rotations by ``angle_rad`` (N,) about unit axes ``u`` (N, 3) -> (N, 3, 3),
    ``R = c I + s [u]x + (1 - c) u u^T``."""
    c, s_ = np.cos(angle_rad), np.sin(angle_rad)
    C = 1.0 - c
    x, y, z = u[:, 0], u[:, 1], u[:, 2]
    return np.stack([np.stack([c + x * x * C, x * y * C - z * s_, x * z * C + y * s_], axis=1),
                     np.stack([y * x * C + z * s_, c + y * y * C, y * z * C - x * s_], axis=1),
                     np.stack([z * x * C - y * s_, z * y * C + x * s_, c + z * z * C], axis=1)], axis=1)


def _rotvecs_to_matrices(rv: np.ndarray) -> np.ndarray:
    """Vectorised Rodrigues: (N, 3) -> (N, 3, 3)."""
    th = np.linalg.norm(rv, axis=1)
    small = th < 1e-12
    R = axis_angle_matrices(rv / np.where(small, 1.0, th)[:, None], th)
    if np.any(small):
        v = rv[small]
        R[small] = np.eye(3) + np.array([[np.zeros(len(v)), -v[:, 2], v[:, 1]], [v[:, 2], np.zeros(len(v)), -v[:, 0]],
                                         [-v[:, 1], v[:, 0], np.zeros(len(v))]]).transpose(2, 0, 1)
    return R


def quat_to_matrix(q_xyzw: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) ``(..., 4)`` xyzw -> rotation matrix ``(..., 3, 3)``."""
    q = np.asarray(q_xyzw, dtype=float)
    if q.shape == (4,):
        return _quat_to_matrix_1(q)
    return Rotation.from_quat(q.reshape(-1, 4)).as_matrix().reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` -> unit quaternion ``(..., 4)`` xyzw with w >= 0."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):
        return _matrix_to_quat_1(R)
    return _matrices_to_quats(R.reshape(-1, 3, 3)).reshape(R.shape[:-2] + (4,))


def make_pose(R: np.ndarray | None = None, p: np.ndarray | None = None) -> np.ndarray:
    """4x4 pose from a 3x3 rotation (default identity) and a translation in metres (default 0)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def pose_from_pq(p: np.ndarray, q_xyzw: np.ndarray) -> np.ndarray:
    """Position(s) ``(..., 3)`` and quaternion(s) ``(..., 4)`` xyzw -> pose(s) ``(..., 4, 4)``."""
    p = np.asarray(p, dtype=float)
    R = quat_to_matrix(q_xyzw)
    T = np.zeros(p.shape[:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T


def pq_from_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pose(s) -> (position ``(..., 3)``, quaternion ``(..., 4)`` xyzw with w >= 0)."""
    T = np.asarray(T, dtype=float)
    return T[..., :3, 3].copy(), matrix_to_quat(T[..., :3, :3])


def inv_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transform(s) ``(..., 4, 4)``."""
    T = np.asarray(T, dtype=float)
    R = T[..., :3, :3]
    Ti = np.zeros_like(T)
    Rt = np.swapaxes(R, -1, -2)
    Ti[..., :3, :3] = Rt
    Ti[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    Ti[..., 3, 3] = 1.0
    return Ti


def translation(p: np.ndarray) -> np.ndarray:
    """Pure translation pose."""
    return make_pose(None, p)


def rpy_to_matrix(rpy: np.ndarray) -> np.ndarray:
    """``(..., 3)`` roll, pitch, yaw in radians -> ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    rpy = np.asarray(rpy, dtype=float)
    if rpy.shape == (3,):
        cr, sr, cp, sp, cy, sy = (np.cos(rpy[0]), np.sin(rpy[0]), np.cos(rpy[1]), np.sin(rpy[1]), np.cos(rpy[2]),
                                  np.sin(rpy[2]))
        return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]])
    return Rotation.from_euler("xyz", rpy.reshape(-1, 3)).as_matrix().reshape(rpy.shape[:-1] + (3, 3))


#: roll-pitch-yaw's gimbal lock: where |sin(pitch)| = |R[2, 0]| reaches this, only yaw -/+ roll is defined and
#: roll is reported as 0 (every rpy conversion of the project uses this one definition)
RPY_LOCK_SIN = 1.0 - 1e-12


def _matrix_to_rpy_1(R) -> np.ndarray:
    s = -float(R[2, 0])
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    p = np.arcsin(s)
    if abs(s) < RPY_LOCK_SIN:
        return np.array([np.arctan2(R[2, 1], R[2, 2]), p, np.arctan2(R[1, 0], R[0, 0])])
    # gimbal lock: only yaw -/+ roll is defined; report roll = 0
    return np.array([0.0, p, np.arctan2(-R[0, 1], R[1, 1])])


def rpy_from_entries(r00, r10, r20, r21, r22, r01, r11) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw (arrays) of rotation matrices given by the entries the angles read (arrays of one
    shape; ``r01`` and ``r11`` are used only at the pitch singularity), with :func:`matrix_to_rpy`'s
    convention there (roll = 0). For callers that get these entries without forming the matrices."""
    s = np.clip(-r20, -1.0, 1.0)
    roll = np.arctan2(r21, r22)
    yaw = np.arctan2(r10, r00)
    lock = np.abs(s) >= RPY_LOCK_SIN
    if lock.any():
        roll = np.where(lock, 0.0, roll)
        yaw = np.where(lock, np.arctan2(-r01, r11), yaw)
    return roll, np.arcsin(s), yaw


def _matrices_to_rpy(R: np.ndarray) -> np.ndarray:
    """Vectorised :func:`_matrix_to_rpy_1` for (N, 3, 3) (same gimbal-lock convention)."""
    return np.stack(rpy_from_entries(R[:, 0, 0], R[:, 1, 0], R[:, 2, 0], R[:, 2, 1], R[:, 2, 2], R[:, 0, 1],
                                     R[:, 1, 1]), axis=1)


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` -> roll, pitch, yaw in radians (pitch in [-pi/2, pi/2]); at the
    pitch singularity roll is reported as 0."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):
        return _matrix_to_rpy_1(R)
    return _matrices_to_rpy(R.reshape(-1, 3, 3)).reshape(R.shape[:-2] + (3,))


def axis_angle_matrix(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """Rotation about a (not necessarily unit) axis by an angle in radians."""
    axis = np.asarray(axis, dtype=float)
    return _rotvec_to_matrix_1(axis / np.linalg.norm(axis) * float(angle_rad))


def rotvec_to_matrix(rv: np.ndarray) -> np.ndarray:
    """Rotation vector(s) ``(..., 3)`` (axis * angle, radians) -> matrices."""
    rv = np.asarray(rv, dtype=float)
    if rv.shape == (3,):
        return _rotvec_to_matrix_1(rv)
    return _rotvecs_to_matrices(rv.reshape(-1, 3)).reshape(rv.shape[:-1] + (3, 3))


def matrix_to_rotvec(R: np.ndarray) -> np.ndarray:
    """Rotation matrices -> rotation vectors (angle in [0, pi])."""
    R = np.asarray(R, dtype=float)
    if R.shape == (3, 3):
        return _matrix_to_rotvec_1(R)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(R.shape[:-2] + (3,))


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Angle in radians of rotation matrix(es), in [0, pi]."""
    R = np.asarray(R, dtype=float)
    c = (np.trace(R, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


def quat_mul_scalar(a, b) -> tuple:
    """The Hamilton product ``a * b`` of two xyzw quaternions given as 4 floats each, as a tuple (scalar
    code, for loops that run per step, where numpy's call overhead would dominate)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def quat_premultiply(a_xyzw: np.ndarray, q_xyzw: np.ndarray, matmul: bool = False) -> np.ndarray:
    """The Hamilton product ``a * q`` of one quaternion ``a`` (4,) with each of ``q`` (N, 4), xyzw, with
    w >= 0: the rotation ``R(a) @ R(q)``. The left multiplication by ``a`` is linear in ``q``: by default
    each output column is a sum of input columns, written out (a BLAS product of these shapes stalls when
    another thread is busy, and scipy's ``Rotation.__mul__`` costs 15x more on 10^5 quaternions).
    ``matmul=True`` takes one BLAS product instead, for the small batches of a process with one thread (the
    exploration's samples); the two agree to the last bit or two, not bit for bit."""
    x, y, z, w = (float(v) for v in a_xyzw)
    L = np.array([[w, -z, y, x],  # rows: x, y, z, w of the product; columns: x, y, z, w of q
                  [z, w, -x, y],
                  [-y, x, w, z],
                  [-x, -y, -z, w]])
    q = np.asarray(q_xyzw, dtype=float)
    out = q @ L.T if matmul else linear_columns(q, L)
    np.negative(out, out=out, where=out[:, 3:] < 0)
    return out


def linear_columns(X: np.ndarray, M: np.ndarray) -> np.ndarray:
    """``X @ M.T`` for a small matrix ``M`` (k, m) and ``X`` (N, m), column by column with the zero terms
    left out (exact for the axis permutations of a world change)."""
    out = np.empty((len(X), len(M)), order="F")
    for i, row in enumerate(M):
        terms = [(float(c), j) for j, c in enumerate(row) if c != 0.0]
        if not terms:
            out[:, i] = 0.0
            continue
        c, j = terms[0]
        np.multiply(X[:, j], c, out=out[:, i])
        for c, j in terms[1:]:
            out[:, i] += c * X[:, j]
    return out


def quat_continuous(q_xyzw: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Flip signs so consecutive valid quaternions ``(N, 4)`` have a non-negative dot product.

    Invalid (NaN) rows are skipped: continuity is kept across gaps, relative to the last valid row.
    """
    q = np.array(q_xyzw, dtype=float, copy=True)
    if valid is None:
        valid = np.all(np.isfinite(q), axis=1)
    idx = np.flatnonzero(valid)
    if len(idx) < 2:
        return q
    v = q[idx]
    d = np.einsum("ij,ij->i", v[1:], v[:-1])  # dot of each valid row with the previous valid row, unflipped
    # row i is flipped when the previous row, as flipped, points away: the flips compose as a running
    # parity of the negative dots, which restarts (unflipped) where a dot is exactly 0
    neg = np.concatenate([[0], np.cumsum(d < 0)])
    restart = np.concatenate([[True], d == 0])
    base = np.maximum.accumulate(np.where(restart, np.arange(len(v)), 0))
    flip = ((neg - neg[base]) % 2).astype(bool)
    if flip.any():
        sign = np.ones(len(q))
        sign[idx[flip]] = -1.0
        q *= sign[:, None]
    return q
