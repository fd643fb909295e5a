"""The tightest clearance of a task, measured on the geometry along the demonstrated path.

Edge checks must be dense enough that the held object moves less than half the tightest clearance between
two checks, and the exploration's line checks use the same resolution; nothing in a task file declares it.

At a demonstrated pose near the scene, the object is slid along each axis of the reference frame and of
the object, both ways, until it touches (conservative advancement on the distance query). The free span
along an axis is the sum of the two ways; the clearance at the pose is half the smallest span: for a nut
on a stud, the radial gap. The task's clearance is the median over the demonstrated poses nearest the
scene, and never more than the gap left at the task's start and goal (the cup rests 1 mm over the shelf
board). The median, not the smallest: a person tilts the object in a few frames (the nut's 0.95 mm radial
gap shrinks to 0.36 mm at the most tilted frame of the remove_nut demonstration), which the planner does not
have to copy; the planner's own checks still find every contact.
"""
from __future__ import annotations

import dataclasses
import logging
import math
from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import pq_from_pose
from tasks.scene import Scene

__all__ = ["ClearanceEstimate", "tightest_clearance", "pose_gap_m", "MIN_CLEARANCE_M", "DemoContact",
           "demo_contact", "settle_free"]

log = logging.getLogger(__name__)

#: the clearance is floored here (a start pose in contact would otherwise ask for infinitely dense checks)
MIN_CLEARANCE_M = 2.5e-4
_TOUCH_M = 1e-5


@dataclass(frozen=True)
class ClearanceEstimate:
    """The tightest clearance (m) and where it was found: the index of the demonstrated pose (or -1 for the
    start, -2 for the goal) and the free spans there (m); ``end_gaps_m`` is the gap at each of the start and
    goal poses given (None for one not given)."""

    clearance_m: float
    at_index: int
    spans_m: tuple
    n_probed: int
    end_gaps_m: tuple = ()

    def as_dict(self) -> dict:
        return {"clearance_mm": round(self.clearance_m * 1000, 4), "at_index": self.at_index,
                "spans_mm": [round(s * 1000, 3) for s in self.spans_m], "n_probed": self.n_probed}


def _slide(scene: Scene, T: np.ndarray, u: np.ndarray, cap_m: float, first_cap_m: float = 0.002,
           stop_m: float = math.inf) -> float:
    """How far the object at world pose ``T`` moves along unit ``u`` before it touches the scene (<= cap).

    Conservative advancement on the distance query. The query's own cap starts at ``first_cap_m`` and
    doubles while the object is that clear: a distance query costs with its cap (the wheel's: 65 us at
    2 mm, 360 us at 4 cm), and a slide spends most of its queries near the touch."""
    s, c = 0.0, min(first_cap_m, cap_m)
    for _ in range(60):
        if s >= stop_m:  # far enough for the caller: a lower bound, after the same steps as the whole slide
            return s
        Ts = T.copy()
        Ts[:3, 3] += s * u
        p, q = pq_from_pose(Ts)
        c = min(c, cap_m - s)
        d = scene.object_clearance_pq(p.tolist(), q.tolist(), c)
        if d <= _TOUCH_M:
            return s
        s += d
        if s >= cap_m:
            return cap_m
        if d >= c:
            c *= 2.0
    return s


def pose_gap_m(scene: Scene, T_world_obj: np.ndarray, cap_m: float) -> float:
    """The object's distance to the scene at one world pose (0 when touching), capped."""
    p, q = pq_from_pose(T_world_obj)
    return max(0.0, scene.object_clearance_pq(p.tolist(), q.tolist(), cap_m))


def _spans(scene: Scene, T: np.ndarray, axes: np.ndarray, cap_m: float) -> np.ndarray:
    return np.array([_slide(scene, T, u, cap_m) + _slide(scene, T, -u, cap_m) for u in axes])


def _min_span(scene: Scene, T: np.ndarray, axes: np.ndarray, cap_m: float) -> float:
    """``_spans(...).min()``, exactly, for less: a slide stops once it is as long as the shortest span so far
    (a span that cannot be the shortest need not be measured to its end; one that can is measured in full,
    with the same steps)."""
    best = math.inf
    for u in axes:
        a = _slide(scene, T, u, cap_m, stop_m=best)
        if a >= best:
            continue
        span = a + _slide(scene, T, -u, cap_m, stop_m=best - a)
        best = min(best, span)
    return best


def _nearest_gaps(scene: Scene, T_path: np.ndarray, cap_m: float, n: int, first_cap_m: float = 0.005) -> np.ndarray:
    """Each pose's gap to the scene (m), exact for at least the ``n`` nearest free poses and at least
    ``first_cap_m`` (a lower bound) for the others: all poses are queried at the cheap cap, and only when
    fewer than ``n`` free poses lie within it are the rest queried at ``cap_m``. The ``n`` nearest and their
    order are those of exact gaps (every pose left at the small cap is farther than any below it)."""
    small = min(first_cap_m, cap_m)
    gaps = np.array([pose_gap_m(scene, T, small) for T in T_path])
    if np.count_nonzero((gaps > _TOUCH_M) & (gaps < small)) < n and small < cap_m:
        for i in np.flatnonzero(gaps >= small):
            gaps[i] = pose_gap_m(scene, T_path[i], cap_m)
    return gaps


def tightest_clearance(scene: Scene, T_ref_path: np.ndarray, T_ref_ends=(), cap_m: float = 0.02,
                       n_probe: int = 12) -> ClearanceEstimate:
    """The tightest clearance along a demonstrated path ``T_ref_path`` (N, 4, 4, reference frame) in
    ``scene``, and at most the gap at each pose of ``T_ref_ends`` (start and goal; None where not known).

    The ``n_probe`` free poses nearest the scene are probed and their median taken (poses in contact are skipped: demonstrations
    graze the walls); ``cap_m`` bounds a span's half (a pose in the open gives ``cap_m``)."""
    T_world_ref = scene.task.T_world_ref
    T_path = np.einsum("ij,njk->nik", T_world_ref, np.asarray(T_ref_path, dtype=float))
    gaps = _nearest_gaps(scene, T_path, 2 * cap_m, n_probe)
    free = np.flatnonzero(gaps > _TOUCH_M)
    order = free[np.argsort(gaps[free], kind="stable")][:n_probe]
    def axes(T):
        return np.concatenate([T_world_ref[:3, :3].T, T[:3, :3].T])

    per = [min(cap_m, _min_span(scene, T_path[i], axes(T_path[i]), 2 * cap_m) / 2) for i in order]
    if per:
        k = int(np.argsort(per, kind="stable")[len(per) // 2])  # the median pose
        T = T_path[order[k]]
        spans = _spans(scene, T, axes(T), 2 * cap_m)  # every span of that pose, for the report
        best = ClearanceEstimate(per[k], int(order[k]), tuple(float(s) for s in spans), len(order))
    else:
        best = ClearanceEstimate(cap_m, -3, (), 0)
    end_gaps = tuple(None if T is None else pose_gap_m(scene, T_world_ref @ T, 2 * cap_m) for T in T_ref_ends)
    for k, g in enumerate(end_gaps):
        if g is not None and g < best.clearance_m:
            best = ClearanceEstimate(g, -1 - k, (), best.n_probed)
    best = dataclasses.replace(best, end_gaps_m=end_gaps)
    if best.clearance_m < MIN_CLEARANCE_M:
        log.warning("the object is %.2f mm from the scene at the %s; the check resolution is floored at a "
                    "clearance of %.2f mm", best.clearance_m * 1000,
                    {-1: "start", -2: "goal"}.get(best.at_index, f"demonstrated pose {best.at_index}"),
                    MIN_CLEARANCE_M * 1000)
        best = dataclasses.replace(best, clearance_m=MIN_CLEARANCE_M)
    return best


@dataclass(frozen=True)
class DemoContact:
    """How the demonstrated poses sit in the geometry: the share of them that penetrate it and the deepest
    penetration (m). ``misplaced``: so many so deep that the geometry and the recording do not match (a
    rigid body's pivot off its mesh's origin, wrong units, the wrong reference body)."""

    colliding_share: float
    max_penetration_m: float
    n_poses: int
    misplaced: bool = False

    def as_dict(self) -> dict:
        return {"colliding_share": round(self.colliding_share, 4),
                "max_penetration_mm": round(self.max_penetration_m * 1000, 3), "n_poses": self.n_poses,
                "misplaced": self.misplaced}


def demo_contact(scene: Scene, T_ref_path: np.ndarray, clearance_m: float, n: int = 60) -> DemoContact:
    """How deep the demonstrated poses go into the geometry. Demonstrations graze the walls of a passage
    (a few poses a fraction of a millimetre in); a quarter of the poses or more, deeper than a millimetre
    and than twice the clearance, means the recording does not match the geometry."""
    T = np.asarray(T_ref_path, dtype=float)
    idx = np.unique(np.linspace(0, len(T) - 1, min(n, len(T))).astype(int))
    T_world = np.einsum("ij,njk->nik", scene.task.T_world_ref, T[idx])
    depth = np.array([scene.object_penetration(Tw) for Tw in T_world])
    share, deepest = float(np.mean(depth > 1e-4)), float(depth.max())
    bad = share >= 0.25 and deepest > max(0.001, 2 * clearance_m)
    return DemoContact(share, deepest, len(T_world), bad)


def settle_free(scene: Scene, T_world_obj: np.ndarray, max_shift_m: float = 0.003, margin_m: float = 5e-5,
                iters: int = 20) -> tuple[np.ndarray, float, float]:
    """A pose in slight contact (a demonstration's first pose, the object resting in its passage) moved out
    of the scene by translations along the contact normals. Returns the pose, how far it moved (m) and the
    depth it is still in (m, 0 when free); it never moves more than ``max_shift_m``."""
    T = np.array(T_world_obj, dtype=float)
    p0 = T[:3, 3].copy()
    depth = 0.0
    for _ in range(iters):
        depth, push = scene.object_push_out(T)
        if depth <= scene.penetration_tol_m / 2:
            return T, float(np.linalg.norm(T[:3, 3] - p0)), 0.0
        step = push / max(np.linalg.norm(push), 1e-12) * (depth + margin_m)
        if np.linalg.norm(T[:3, 3] + step - p0) > max_shift_m:
            break
        T[:3, 3] += step
    return np.array(T_world_obj, dtype=float), 0.0, float(depth)
