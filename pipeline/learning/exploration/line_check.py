"""The straight SE(3) line check between two object poses, by conservative advancement (paper Section 4.2's
connectivity test), so that no point of the object moves more than half the tightest clearance between
checks: it cannot tunnel through a passage."""
from __future__ import annotations

import math

from mocap_io.transforms import quat_mul_scalar
from pipeline.learning.exploration.sampling import QueryChecker

__all__ = ["line_free"]


def line_free(chk: QueryChecker, q0, p0, q1, p1, radius: float, res: float) -> bool:
    """Is the straight SE(3) line from world pose (p0, q0) to (p1, q1) free (xyzw quaternions, metres)?

    Conservative advancement: at parameter s the object is d(s) away from the environment, and no point
    of it moves more than L ds (L = |dp| + angle x radius), so s may advance by max(d, res) / L; ``res``
    (half the tightest clearance) bounds the step where the object is in contact range, so the check
    cannot tunnel through a passage. The distance query's cap starts at 4 res and doubles while the
    object is that clear, up to the rest of the line: a clearance of L (1 - s) proves the rest free (why 4 res:
    docs/defaults.md)."""
    # relative rotation q0^-1 q1 (shortest way) as axis u and angle th
    rx, ry, rz, rw = quat_mul_scalar((-q0[0], -q0[1], -q0[2], q0[3]), q1)
    if rw < 0.0:
        rx, ry, rz, rw = -rx, -ry, -rz, -rw
    sn = math.sqrt(rx * rx + ry * ry + rz * rz)
    th = 2.0 * math.atan2(sn, rw)
    ux, uy, uz = (rx / sn, ry / sn, rz / sn) if sn > 1e-12 else (0.0, 0.0, 0.0)
    dx, dy, dz = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    L = math.sqrt(dx * dx + dy * dy + dz * dz) + th * radius
    if L <= res:
        return True
    cap = 4.0 * res
    s = res / L  # the start pose is known to be free
    ax, ay, az, aw = q0
    # q0 * (u sin h, cos h) = cos h q0 + sin h (q0 * (u, 0)); the second term once
    bx, by, bz, bw = aw * ux + ay * uz - az * uy, aw * uy - ax * uz + az * ux, aw * uz + ax * uy - ay * ux, \
        -ax * ux - ay * uy - az * uz
    while s < 1.0:
        h = 0.5 * s * th
        sh, ch = math.sin(h), math.cos(h)
        q = (ch * ax + sh * bx, ch * ay + sh * by, ch * az + sh * bz, ch * aw + sh * bw)
        p = [p0[0] + s * dx, p0[1] + s * dy, p0[2] + s * dz]
        rest = L * (1.0 - s)
        c = min(cap, rest)
        d = chk.clearance_pq(p, q, c)
        if d >= rest:
            return True
        if d < -chk.penetration_tol_m:  # the deepest penetration found: the contact check's own test
            return False
        if d >= c:
            cap = 2.0 * cap
        s += max(d, res) / L
    return True
