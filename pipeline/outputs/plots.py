"""Plots of the learned constraints: the paper's Fig. 5 (ratio, TVD, staircase; guiding TSR bounds)."""
from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")  # headless: the plots are files
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mocap_io.atomic import atomic_write_bytes  # noqa: E402
from pipeline.learning.guiding import frame_coordinates  # noqa: E402

__all__ = ["plot_ratio", "plot_tsrs"]


def _save(fig, path) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())


def _clock(t: np.ndarray) -> tuple[np.ndarray, float, str]:
    """The times to plot, the offset taken off them, and the axis label: a take on a wall clock (a bag's
    header stamps, ~1.7e9 s) is shown from its first pose, which the label names; any other as it is."""
    if len(t) and t[0] > 86_400.0:
        return t - t[0], float(t[0]), f"time after {t[0]:.3f} s on the demonstration's clock (s)"
    return t, 0.0, "time on the demonstration's clock (s)"


def plot_ratio(L, path, passage_time_s: float | None = None) -> None:
    """Raw feasible-sample ratio, TV-denoised ratio and staircase over demonstration time, with the
    segment boundaries (and the true passage time when known)."""
    fig, ax = plt.subplots(figsize=(9, 3.6))
    t, t0, label = _clock(np.asarray(L.times_s, dtype=float))
    ax.plot(t, L.ratios, ".", ms=3, color="0.55", label="feasible-sample ratio")
    ax.plot(t, L.smoothed, "-", lw=1.5, color="tab:blue", label="TV-denoised")
    ax.step(t, L.staircase, where="post", lw=2.2, color="tab:orange", label=f"staircase (k = {len(L.segments)})")
    for s, _ in L.segments[1:]:
        ax.axvline(t[s], color="tab:red", lw=1, ls="--")
    if passage_time_s is not None:
        ax.axvline(passage_time_s - t0, color="k", lw=1, ls=":", label="true passage time")
    for (s, e), tsr in L.guiding_ref:
        ax.text((t[s] + t[min(e, len(t) - 1)]) / 2, 1.04, "free" if tsr is None else "TSR", ha="center", fontsize=8)
    ax.set_ylim(-0.05, 1.12)
    ax.set_xlabel(label)
    ax.set_ylabel("ratio")
    ax.set_title(f"{L.task}: feasible-sample ratio and segments")
    ax.legend(loc="center right", fontsize=8)
    _save(fig, path)
    plt.close(fig)


def plot_tsrs(L, path) -> None:
    """The demonstrated path's coordinates in each guiding TSR's frame, with that TSR's position bounds
    shaded over its segment (like the paper's Fig. 5 b-c)."""
    bounded = [(seg, tsr) for seg, tsr in L.guiding_ref if tsr is not None]
    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    t, _, label = _clock(np.asarray(L.times_s, dtype=float))
    for k, ax in enumerate(axes):
        for (s, e), tsr in bounded:
            R_f, o = tsr.T0_w[:3, :3], tsr.T0_w[:3, 3]
            C = frame_coordinates(L.T_ref_obj, R_f, o)
            ax.plot(t, C[:, k] * 1000, lw=0.8, color="0.6")
            ax.plot(t[s:e], C[s:e, k] * 1000, lw=1.8, color="tab:blue")
            lo, hi = tsr.Bw[k]
            ax.fill_between([t[s], t[min(e, len(t) - 1)]], lo * 1000, hi * 1000, color="tab:orange", alpha=0.35)
        ax.set_ylabel(f"{'xyz'[k]} in TSR frame (mm)")
        ymax = max([abs(tsr.Bw[k]).max() * 1000 * 3 for _, tsr in bounded if np.all(np.isfinite(tsr.Bw[k]))] + [10])
        ax.set_ylim(-ymax, ymax)
    axes[-1].set_xlabel(label)
    axes[0].set_title(f"{L.task}: guiding TSR position bounds (orange) and the demonstrated path (blue: its segment)")
    _save(fig, path)
    plt.close(fig)
