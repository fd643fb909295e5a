"""Segmenting the feasible-sample ratio signal (paper Section 4.3).

``tv_denoise`` is Condat's direct algorithm (IEEE SPL 2013) for the exact minimiser of
0.5 ||x - y||^2 + lam * sum |x[i+1] - x[i]|; ``fit_staircase`` is the exact least-squares k-stair fit
(equation 2) by dynamic programming over stair starts (O(k n^2), vectorised), not the combinatorial
search; ``choose_k`` picks the number of stairs (equations 3-5) by the 1 % rule, as read here: E_k is the
best k-stair SSE normalised by E_1, and k is the smallest count whose next stair improves E by < 1 %.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["tv_denoise", "fit_staircase", "choose_k", "segment", "Segmentation"]


def tv_denoise(y: np.ndarray, lam: float) -> np.ndarray:
    """Exact 1-D total-variation denoising (Condat 2013, direct O(n) typical, O(n^2) worst case)."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if lam < 0:
        raise ValueError(f"lam must be >= 0, not {lam}")
    if n == 0 or lam == 0:
        return y.copy()
    x = np.empty(n)
    yl = y.tolist()
    k = k0 = kplus = kminus = 0
    umin, umax = lam, -lam
    vmin, vmax = yl[0] - lam, yl[0] + lam
    twolam, minlam = 2.0 * lam, -lam
    while True:
        while k == n - 1:  # right boundary
            # (kminus and kplus never fall below k0, so the stretches below are never empty)
            if umin < 0.0:  # vmin too high: negative jump
                x[k0:kminus + 1] = vmin
                k = k0 = kminus = kminus + 1
                vmin, umin = yl[k], lam
                umax = vmin + umin - vmax
            elif umax > 0.0:  # vmax too low: positive jump
                x[k0:kplus + 1] = vmax
                k = k0 = kplus = kplus + 1
                vmax, umax = yl[k], minlam
                umin = vmax + umax - vmin
            else:
                vmin += umin / (k - k0 + 1)
                x[k0:k + 1] = vmin
                return x
        umin += yl[k + 1] - vmin
        if umin < minlam:  # negative jump
            x[k0:kminus + 1] = vmin
            k0 = kminus + 1
            k = kplus = kminus = k0
            vmin = yl[k]
            vmax = vmin + twolam
            umin, umax = lam, minlam
            continue
        umax += yl[k + 1] - vmax
        if umax > lam:  # positive jump
            x[k0:kplus + 1] = vmax
            k0 = kplus + 1
            k = kplus = kminus = k0
            vmax = yl[k]
            vmin = vmax - twolam
            umin, umax = lam, minlam
            continue
        k += 1  # no jump
        if umin >= lam:
            kminus = k
            vmin += (umin - lam) / (kminus - k0 + 1)
            umin = lam
        if umax <= minlam:
            kplus = k
            vmax += (umax + lam) / (kplus - k0 + 1)
            umax = minlam


def _sse_table(y: np.ndarray):
    c1 = np.r_[0.0, np.cumsum(y)]
    c2 = np.r_[0.0, np.cumsum(y * y)]

    def sse(i, j):  # of y[i:j], arrays allowed
        m = j - i
        s = c1[j] - c1[i]
        return c2[j] - c2[i] - s * s / np.maximum(m, 1)

    return sse, c1


def fit_staircase(y: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray, float]:
    """Best k-stair piecewise-constant fit of ``y`` (least squares, eq. 2), exactly, by dynamic programming.

    Returns ``(starts, levels, sse)``: the stairs' start indices (``starts[0] == 0``, increasing), their
    levels (the means of their parts) and the sum of squared errors."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if not 1 <= k <= n:
        raise ValueError(f"k must be in 1..{n} for a signal of length {n}, not {k}")
    sse, c1 = _sse_table(y)
    INF = np.inf
    D = np.full((k + 1, n + 1), INF)  # D[m, j]: best SSE of y[:j] with m stairs
    arg = np.zeros((k + 1, n + 1), dtype=np.int64)
    j = np.arange(n + 1)
    D[1] = sse(np.zeros(n + 1, dtype=np.int64), j)
    D[1, 0] = INF
    for m in range(2, k + 1):
        for jj in range(m, n + 1):
            i = np.arange(m - 1, jj)  # the last stair is y[i:jj]
            c = D[m - 1, i] + sse(i, np.full_like(i, jj))
            b = int(np.argmin(c))
            D[m, jj] = c[b]
            arg[m, jj] = i[b]
    starts = [0] * k
    jj = n
    for m in range(k, 1, -1):
        starts[m - 1] = int(arg[m, jj])
        jj = starts[m - 1]
    starts = np.array(starts, dtype=np.int64)
    ends = np.r_[starts[1:], n]
    levels = np.array([(c1[e] - c1[s]) / (e - s) for s, e in zip(starts, ends)])
    return starts, levels, float(max(D[k, n], 0.0))


def choose_k(y: np.ndarray, k_max: int = 5, rel_improvement: float = 0.01) -> int:
    """Number of stairs: the smallest k with (E_k - E_{k+1}) / E_1 < ``rel_improvement`` (the 1 % rule),
    E_k being the best k-stair SSE; k_max if every added stair still helps."""
    y = np.asarray(y, dtype=float)
    k_max = max(1, min(k_max, len(y)))
    E = [fit_staircase(y, k)[2] for k in range(1, k_max + 1)]
    if E[0] <= 1e-15:
        return 1
    for k in range(1, k_max):
        if (E[k - 1] - E[k]) / E[0] < rel_improvement:
            return k
    return k_max


@dataclass(frozen=True)
class Segmentation:
    """Ratios, their TV-smoothed version, the staircase and the segments as half-open index ranges."""

    ratios: np.ndarray
    smoothed: np.ndarray
    staircase: np.ndarray
    segments: tuple  # ((start, end), ...) covering 0..n
    k: int


def segment(ratios: np.ndarray, lam: float = 0.5, k_max: int = 5, rel_improvement: float = 0.01) -> Segmentation:
    """Feasible-sample ratio -> TVD -> staircase fit with k chosen by the 1 % rule -> segments."""
    r = np.asarray(ratios, dtype=float)
    x = tv_denoise(r, lam)
    k = choose_k(x, k_max, rel_improvement)
    starts, levels, _ = fit_staircase(x, k)
    ends = np.r_[starts[1:], len(r)]
    stair = np.concatenate([np.full(e - s, lv) for s, e, lv in zip(starts, ends, levels)])
    return Segmentation(ratios=r, smoothed=x, staircase=stair, segments=tuple((int(s), int(e)) for s, e in zip(starts, ends)),
                        k=k)
