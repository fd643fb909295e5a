"""Retiming a validated joint path into a trajectory.

- ``toppra`` (default): TOPP-RA (Pham & Pham 2018) with joint velocity limits (the URDF's, scaled) and
  acceleration limits, ``ParametrizeConstAccel`` output, on a cubic spline through the path densified
  linearly (a spline through sparse waypoints bulges between them). The spline is not the piecewise-linear
  path that was validated, so the sampled trajectory is re-validated; when it fails, the path is densified
  further, and as a last resort each edge is timed rest-to-rest (exactly the validated lines).
- ``ruckig``: jerk-limited. The free Ruckig takes no intermediate waypoints, so the path is chained as
  point-to-point pieces that start and end at rest with phase synchronization, which makes every piece the
  straight joint-space line of its edge: the validated geometry exactly, at the cost of a stop at every
  waypoint (collinear waypoints are merged first).

Both are checked by :func:`check_trajectory` at 1 kHz: positions, velocities, accelerations (and jerk for
ruckig) within limits, and the path validation re-run on the samples.
"""
from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint
from ruckig import InputParameter, Result, Ruckig, Synchronization
from ruckig import Trajectory as RTraj

from pipeline.core.errors import RetimingError

__all__ = ["Retimer", "RetimeConfig", "Trajectory", "retime", "check_trajectory", "LimitReport"]


class Retimer(StrEnum):
    """The time parametrizations; a ``StrEnum`` (members print as, and compare equal to, their values).
    ``TOPPRA_REST_TO_REST`` is toppra's fallback, never asked for: each edge timed from rest to rest."""

    TOPPRA = "toppra"
    RUCKIG = "ruckig"
    TOPPRA_REST_TO_REST = "toppra-rest-to-rest"

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RetimeConfig:
    """The retimer and its limits; the acceleration and jerk limits are one scalar for every joint, unless the
    robot file gives its own acceleration limits."""

    retimer: Retimer = Retimer.TOPPRA
    velocity_scale: float = 0.5  # velocity limit = this x the URDF's
    accel_rad_s2: float = 1.5  # acceleration limit per joint
    jerk_rad_s3: float = 15.0  # jerk limit per joint (ruckig)
    densify_rad: float = 0.01  # linear spacing of the path before the toppra spline
    gridpoints: int = 400  # toppra's grid, besides the spline's knots and their midpoints
    sample_hz: float = 1000.0  # the check's and the execution's sampling rate
    max_refinements: int = 3  # times the path is densified 4x when the spline leaves the validated corridor


@dataclass(frozen=True)
class Trajectory:
    """Samples at ``sample_hz``: times (N,), positions/velocities/accelerations (N, dof), the limits
    (dof,), the limit ratios measured on the samples (:func:`check_trajectory`), and the attempts the
    retimer made (each a dict with ``ok`` and ``reason``). ``meta``: the retimer's own details."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    retimer: Retimer | str
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    sample_hz: float = 1000.0
    limit_ratios: dict | None = None
    attempts: tuple = ()

    @property
    def duration_s(self) -> float:
        return float(self.t[-1])

    def at(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Linearly interpolated (q, qd) at a time (clamped to the trajectory)."""
        k = np.clip(time_s * self.sample_hz, 0, len(self.t) - 1)
        i = int(np.floor(k))
        j = min(i + 1, len(self.t) - 1)
        f = k - i
        return self.q[i] * (1 - f) + self.q[j] * f, self.qd[i] * (1 - f) + self.qd[j] * f


@dataclass(frozen=True)
class LimitReport:
    ok: bool
    max_ratio: dict
    reason: str = ""


def _densify(path: np.ndarray, spacing: float) -> np.ndarray:
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(np.ceil(np.abs(b - a).max() / spacing)))
        out.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    return np.array(out)


def _dedupe(path: np.ndarray) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(path)) if np.abs(path[i] - path[i - 1]).max() > 1e-9]
    return path[keep]


def _merge_collinear(path: np.ndarray, tol: float = 1e-7) -> np.ndarray:
    out = [path[0]]
    for i in range(1, len(path) - 1):
        a, b, c = out[-1], path[i], path[i + 1]
        u, w = b - a, c - a
        nw = np.linalg.norm(w)
        if nw > 0 and np.linalg.norm(u - w * (u @ w) / nw ** 2) < tol and (u @ w) > 0 and np.linalg.norm(u) < nw:
            continue
        out.append(b)
    out.append(path[-1])
    return np.array(out)


def _toppra(path: np.ndarray, v: np.ndarray, a: np.ndarray, cfg: RetimeConfig, spacing: float):
    ta.setup_logging("WARNING")
    P = _densify(path, spacing)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
    s /= s[-1]
    spline = ta.SplineInterpolator(s, P, bc_type="clamped")
    cons = [constraint.JointVelocityConstraint(np.c_[-v, v]), constraint.JointAccelerationConstraint(np.c_[-a, a])]
    # constraints hold at the gridpoints only: put them on every knot and between knots, where the
    # spline's curvature (and with it the joint acceleration) peaks at the path's corners
    grid = np.unique(np.r_[s, (s[:-1] + s[1:]) / 2, np.linspace(0, 1, cfg.gridpoints)])
    inst = algo.TOPPRA(cons, spline, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    jt = inst.compute_trajectory(0.0, 0.0)
    if jt is None:
        raise RetimingError(f"toppra found no feasible time parametrization of the {len(path)}-waypoint path "
                            f"(velocity limits {v.min():.2f}-{v.max():.2f} rad/s, acceleration {a.max():.2f} rad/s^2)")
    n = int(np.ceil(jt.duration * cfg.sample_hz)) + 1
    t = np.arange(n) / cfg.sample_hz
    t[-1] = min(t[-1], jt.duration)
    q, qd, qdd = jt(t), jt(t, 1), jt(t, 2)
    q[-1], qd[-1] = P[-1], 0.0 * qd[-1]
    return t, q, qd, qdd


def _ruckig(path: np.ndarray, v: np.ndarray, a: np.ndarray, j: np.ndarray, cfg: RetimeConfig):
    dof = path.shape[1]
    otg = Ruckig(dof)
    ts, qs, qds, qdds = [], [], [], []
    t0 = 0.0
    for a_, b_ in zip(path[:-1], path[1:]):
        inp = InputParameter(dof)
        inp.current_position, inp.target_position = a_.tolist(), b_.tolist()
        inp.current_velocity = inp.current_acceleration = [0.0] * dof
        inp.target_velocity = inp.target_acceleration = [0.0] * dof
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = v.tolist(), a.tolist(), j.tolist()
        inp.synchronization = Synchronization.Phase
        tr = RTraj(dof)
        r = otg.calculate(inp, tr)
        if r not in (Result.Working, Result.Finished):
            raise RetimingError(f"ruckig failed on a path piece ({r})")
        d = tr.duration
        n = max(1, int(np.ceil(d * cfg.sample_hz)))
        for k in range(0 if not ts else 1, n + 1):
            tt = min(k / cfg.sample_hz, d)
            p, vv, aa = tr.at_time(tt)
            ts.append(t0 + tt)
            qs.append(p)
            qds.append(vv)
            qdds.append(aa)
        t0 += d
    t = np.array(ts)
    # resample on a uniform clock (pieces end at fractional sample times)
    tu = np.arange(int(np.floor(t[-1] * cfg.sample_hz)) + 1) / cfg.sample_hz
    if tu[-1] < t[-1]:
        tu = np.r_[tu, t[-1]]
    Q, QD, QDD = np.array(qs), np.array(qds), np.array(qdds)
    interp = lambda Y: np.stack([np.interp(tu, t, Y[:, i]) for i in range(dof)], axis=1)  # noqa: E731
    return tu, interp(Q), interp(QD), interp(QDD)


def check_trajectory(tr: Trajectory, lower: np.ndarray, upper: np.ndarray, continuous: np.ndarray,
                     slack: float = 1e-3) -> LimitReport:
    """Limit ratios at the samples (<= 1 + slack passes): position, velocity, acceleration and, for
    ruckig, jerk (finite differences of the sampled accelerations)."""
    nc = ~np.asarray(continuous, dtype=bool)
    pos = 0.0
    if np.any(nc):
        over = np.maximum(lower[nc] - tr.q[:, nc], tr.q[:, nc] - upper[nc])
        pos = float(max(0.0, over.max()))
    r = {"position_excess_rad": pos,
         "velocity": float(np.max(np.abs(tr.qd) / tr.v_max)),
         "acceleration": float(np.max(np.abs(tr.qdd) / tr.a_max))}
    if tr.j_max is not None and len(tr.t) > 2:
        jerk = np.diff(tr.qdd, axis=0) / np.diff(tr.t)[:, None]
        r["jerk"] = float(np.max(np.abs(jerk) / tr.j_max))
    bad = [k for k in ("velocity", "acceleration", "jerk") if r.get(k, 0.0) > 1 + slack]
    if pos > 1e-6:
        bad.append("position")
    return LimitReport(not bad, r, "" if not bad else f"limits exceeded: {', '.join(bad)} (ratios {r})")


def _fit_toppra(path: np.ndarray, v, a, cfg: RetimeConfig, spacing: float, meta: dict) -> Trajectory:
    """toppra enforces the limits at its gridpoints; between them the sampled trajectory can exceed them a
    little: the limits given to toppra are tightened by the measured excess until the samples fit."""
    dof = path.shape[1]
    va, aa = v * 0.99, a * 0.98
    for _ in range(5):
        t, q, qd, qdd = _toppra(path, va, aa, cfg, spacing)
        tr = Trajectory(t, q, qd, qdd, Retimer.TOPPRA, v, a, None, {**meta, "densify_rad": spacing}, cfg.sample_hz)
        ratios = check_trajectory(tr, np.full(dof, -np.inf), np.full(dof, np.inf), np.ones(dof, bool)).max_ratio
        if ratios["velocity"] <= 1 and ratios["acceleration"] <= 1:
            break
        va = va / max(1.0, ratios["velocity"] * 1.02)
        aa = aa / max(1.0, ratios["acceleration"] * 1.02)
    return tr


def _retime_toppra(path: np.ndarray, v, a, cfg: RetimeConfig, validate, meta: dict, attempts: list) -> Trajectory:
    """toppra's spline, densified until ``validate`` passes on its samples; failing that, each edge timed
    rest to rest (the validated lines exactly)."""
    dof = path.shape[1]
    spacing = cfg.densify_rad
    for _ in range(cfg.max_refinements + 1):
        tr = _fit_toppra(path, v, a, cfg, spacing, meta)
        ok, why = (True, "") if validate is None else validate(tr.q)
        attempts.append({"densify_rad": spacing, "ok": ok, "reason": why})
        if ok:
            return tr
        log.info("toppra spline left the validated corridor (%s); densifying to %.4f rad", why, spacing / 4)
        spacing /= 4
    log.warning("toppra's spline kept leaving the corridor; timing each edge rest-to-rest instead")
    t, q, qd, qdd = _ruckig(_merge_collinear(path), v, a, np.full(dof, 1e3 * cfg.jerk_rad_s3), cfg)
    tr = Trajectory(t, q, qd, qdd, Retimer.TOPPRA_REST_TO_REST, v, a, None, {**meta, "fallback": True}, cfg.sample_hz)
    return _validated(tr, validate, attempts)


def _validated(tr: Trajectory, validate, attempts: list) -> Trajectory:
    if validate is not None:
        ok, why = validate(tr.q)
        attempts.append({"ok": ok, "reason": why})
        if not ok:
            raise RetimingError(f"the retimed trajectory leaves the validated path: {why}")
    return tr


def retime(path: np.ndarray, velocity_limits: np.ndarray, cfg: RetimeConfig = RetimeConfig(), validate=None,
           lower=None, upper=None, continuous=None, accel_limits: np.ndarray | None = None) -> Trajectory:
    """Time-parametrize a joint path (N, dof). ``validate(q_samples) -> (ok, reason)`` re-checks the
    geometry on the samples (e.g. :func:`validate_path` on every 10th sample); toppra's spline is refined,
    and finally replaced by rest-to-rest pieces, until it passes. ``accel_limits`` (dof,), rad/s^2 (the
    robot file's), replace ``cfg.accel_rad_s2``. Raises :class:`RetimingError`."""
    try:
        retimer = Retimer(cfg.retimer)
    except ValueError:
        raise ValueError(f"unknown retimer {cfg.retimer!r} (toppra or ruckig)") from None
    path = _dedupe(np.asarray(path, dtype=float))
    if len(path) < 2:
        raise RetimingError("the path has fewer than two distinct configurations")
    dof = path.shape[1]
    v = np.broadcast_to(np.asarray(velocity_limits, dtype=float) * cfg.velocity_scale, (dof,)).copy()
    a = np.full(dof, cfg.accel_rad_s2) if accel_limits is None else np.broadcast_to(np.asarray(accel_limits, dtype=float), (dof,)).copy()
    j = np.full(dof, cfg.jerk_rad_s3)
    meta = {"n_waypoints": len(path)}
    attempts: list = []
    if retimer is Retimer.TOPPRA:
        tr = _retime_toppra(path, v, a, cfg, validate, meta, attempts)
    elif retimer is Retimer.RUCKIG:
        t, q, qd, qdd = _ruckig(_merge_collinear(path), v, a, j, cfg)
        tr = _validated(Trajectory(t, q, qd, qdd, Retimer.RUCKIG, v, a, j, meta, cfg.sample_hz), validate, attempts)
    else:
        raise ValueError(f"{retimer} is a fallback, not a retimer to ask for (toppra or ruckig)")
    ratios = None
    if lower is not None:
        rep = check_trajectory(tr, lower, upper, continuous)
        if not rep.ok:
            raise RetimingError(f"{tr.retimer}: {rep.reason}")
        ratios = rep.max_ratio
    return dataclasses.replace(tr, limit_ratios=ratios, attempts=tuple(attempts))
