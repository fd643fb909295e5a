"""Retiming (:mod:`pipeline.execution.retiming`): the limits hold, the toppra spline stays in the validated
corridor, a violation is caught, a degenerate path is refused."""
import numpy as np
import pytest

from pipeline.core.errors import RetimingError
from pipeline.execution.retiming import RetimeConfig, Trajectory, check_trajectory, retime

V = np.array([1.0, 1.5, 2.0])


def zigzag(n=8, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(np.r_[[np.zeros(3)], rng.uniform(-0.4, 0.4, (n - 1, 3))], axis=0)


def on_polyline(P, Q, tol=1e-6):
    """Distance of each sample in Q to the piecewise-linear path P."""
    d = np.full(len(Q), np.inf)
    for a, b in zip(P[:-1], P[1:]):
        ab = b - a
        t = np.clip(((Q - a) @ ab) / max(ab @ ab, 1e-18), 0, 1)
        d = np.minimum(d, np.linalg.norm(Q - (a + t[:, None] * ab), axis=1))
    return d


@pytest.mark.parametrize("retimer", ["toppra", "ruckig"])
def test_retimed_trajectories_respect_the_limits(retimer):
    P = zigzag()
    lo, hi = np.full(3, -5.0), np.full(3, 5.0)
    cfg = RetimeConfig(retimer=retimer, velocity_scale=1.0, accel_rad_s2=2.0, jerk_rad_s3=20.0)
    tr = retime(P, V, cfg, lower=lo, upper=hi, continuous=np.zeros(3, bool))
    rep = check_trajectory(tr, lo, hi, np.zeros(3, bool))
    assert rep.ok, rep.reason
    assert rep.max_ratio["velocity"] <= 1.001 and rep.max_ratio["acceleration"] <= 1.001
    assert np.allclose(tr.q[0], P[0], atol=1e-6) and np.allclose(tr.q[-1], P[-1], atol=1e-6)
    assert np.allclose(np.diff(tr.t), 1e-3, atol=1e-9) or np.diff(tr.t)[-1] <= 1e-3
    if retimer == "ruckig":
        assert rep.max_ratio["jerk"] <= 1.001
        assert on_polyline(P, tr.q).max() < 1e-6  # rest-to-rest phase-synchronized pieces: the exact lines


def test_toppra_spline_is_refined_until_it_stays_in_the_corridor():
    P = zigzag(6, seed=1)
    calls = []

    def corridor(q):  # within 2 mrad of the validated polyline
        d = on_polyline(P, q).max()
        calls.append(d)
        return d < 2e-3, f"{d:.4f} rad off the path"

    tr = retime(P, V, RetimeConfig(densify_rad=0.2), validate=corridor)
    assert calls and calls[-1] < 2e-3
    assert on_polyline(P, tr.q).max() < 2e-3
    assert len(tr.attempts) >= 1


def test_limit_check_catches_a_violation():
    t = np.arange(0, 1.001, 1e-3)
    q = np.c_[np.sin(3 * t), t, t]
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    tr = Trajectory(t, q, qd, qdd, "test", np.array([1.0, 2, 2]), np.array([20.0, 20, 20]))
    rep = check_trajectory(tr, np.full(3, -5.0), np.full(3, 5.0), np.zeros(3, bool))
    assert not rep.ok and "velocity" in rep.reason and rep.max_ratio["velocity"] > 2.9
    rep = check_trajectory(tr, np.full(3, -5.0), np.array([0.5, 5, 5]), np.zeros(3, bool))
    assert "position" in rep.reason


def test_retime_rejects_a_degenerate_path():
    with pytest.raises(RetimingError, match="two distinct"):
        retime(np.zeros((3, 3)), V)
