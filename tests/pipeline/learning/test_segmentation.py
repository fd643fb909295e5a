import itertools

import numpy as np
import pytest
from scipy.optimize import minimize

from pipeline.learning.segmentation import choose_k, fit_staircase, segment, tv_denoise


def kkt_ok(y, x, lam, tol=1e-9):
    """x minimises 0.5||x-y||^2 + lam*TV(x) iff z_j = -sum_{i<=j}(y_i - x_i) satisfies |z_j| <= lam,
    z_{n-1} = 0, and z_j = lam*sign(x_{j+1} - x_j) wherever x jumps."""
    z = -np.cumsum(y - x)
    if abs(z[-1]) > tol * max(1, len(y)):
        return False
    z = z[:-1]
    d = np.diff(x)
    if np.any(np.abs(z) > lam + tol):
        return False
    jump = np.abs(d) > 1e-9
    return bool(np.all(np.abs(z[jump] - lam * np.sign(d[jump])) < 1e-7))


@pytest.mark.parametrize("seed", range(30))
def test_tv_denoise_satisfies_the_optimality_conditions(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 80))
    y = np.cumsum(rng.normal(size=n)) * rng.uniform(0.1, 3) + rng.normal(size=n)
    lam = float(rng.uniform(0.01, 5))
    x = tv_denoise(y, lam)
    assert kkt_ok(y, x, lam)


def test_tv_denoise_matches_an_independent_solver():
    rng = np.random.default_rng(3)
    y = np.r_[np.zeros(10), np.ones(10), 0.3 * np.ones(10)] + 0.1 * rng.normal(size=30)
    lam = 0.4
    n = len(y)
    D = np.diff(np.eye(n), axis=0)  # (Dx)_i = x_{i+1} - x_i
    # the dual problem: min_z 0.5 ||y - D^T z||^2 s.t. |z_i| <= lam (a smooth box-constrained QP); x = y - D^T z
    g = lambda z: (0.5 * np.sum((y - D.T @ z) ** 2), -D @ (y - D.T @ z))  # noqa: E731
    res = minimize(g, np.zeros(n - 1), jac=True, method="L-BFGS-B", bounds=[(-lam, lam)] * (n - 1),
                   options={"maxiter": 50000, "ftol": 1e-16, "gtol": 1e-13})
    ref = y - D.T @ res.x
    x = tv_denoise(y, lam)
    f = lambda x: 0.5 * np.sum((x - y) ** 2) + lam * np.sum(np.abs(np.diff(x)))  # noqa: E731
    assert f(x) <= f(ref) + 1e-9
    assert np.max(np.abs(x - ref)) < 1e-5


def test_tv_limits():
    y = np.array([3.0, -1.0, 2.0, 0.5])
    assert np.allclose(tv_denoise(y, 0.0), y)
    assert np.allclose(tv_denoise(y, 1e6), y.mean())  # huge lam: a constant at the mean


def exhaustive(y, k):
    n = len(y)
    best = (np.inf, None)
    for cuts in itertools.combinations(range(1, n), k - 1):
        b = (0,) + cuts + (n,)
        e = sum(np.sum((y[b[i]:b[i + 1]] - y[b[i]:b[i + 1]].mean()) ** 2) for i in range(k))
        if e < best[0] - 1e-12:
            best = (e, b[:-1])
    return best


@pytest.mark.parametrize("seed", range(12))
def test_fit_staircase_equals_exhaustive_search(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 14))
    y = np.repeat(rng.uniform(0, 1, 4), n // 4 + 1)[:n] + 0.1 * rng.normal(size=n)
    for k in range(1, 5):
        if k > n:
            continue
        starts, levels, sse = fit_staircase(y, k)
        e, b = exhaustive(y, k)
        assert np.isclose(sse, e, atol=1e-10)
        assert starts[0] == 0 and np.all(np.diff(starts) > 0) and len(starts) == k
        fit = np.concatenate([np.full(t - s, lv) for s, t, lv in zip(starts, np.r_[starts[1:], n], levels)])
        assert np.isclose(np.sum((fit - y) ** 2), sse)


def test_choose_k_and_segment_find_three_stairs():
    rng = np.random.default_rng(0)
    y = np.r_[0.03 * np.ones(60), 0.4 * np.ones(30), 0.95 * np.ones(110)] + 0.03 * rng.normal(size=200)
    assert choose_k(tv_denoise(y, 0.3), 5) == 3
    s = segment(y, lam=0.3)
    assert s.k == 3 and s.segments[0][0] == 0 and s.segments[-1][1] == 200
    assert abs(s.segments[1][0] - 60) <= 2 and abs(s.segments[2][0] - 90) <= 2
    assert choose_k(np.ones(50), 5) == 1
