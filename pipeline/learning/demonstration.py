"""Filter and align one demonstration (paper Section 4, preprocessing).

Filtering (per rigid body): outlier spikes rejected against a rolling median; positions RTS-smoothed with a
constant-velocity Kalman model (filterpy), occluded frames predicted only, so gaps are filled by the
smoother; orientations smoothed the same way in local tangent-space charts (rotation vectors about a
window's central orientation), never on raw quaternion components; quaternion signs continuous.
Alignment: the moving object in the reference frame, ``T_ref_obj = inv(T_mocap_ref) @ T_mocap_obj``, with a
robust static estimate of the reference body's pose and the task's reference sub-frame (a stud, a shelf
compartment); idle start and end trimmed; resampled (SLERP) to a fixed number of poses.
"""
from __future__ import annotations

import dataclasses
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation, Slerp

import mocap_io
from mocap_io import Take
from mocap_io.take import RigidBodyTrack
from mocap_io.transforms import inv_pose, make_pose, pose_from_pq, quat_continuous
from pipeline.core.errors import DemonstrationError, TakeFileError

__all__ = ["FilterConfig", "AlignConfig", "Demonstration", "filter_track", "align", "load_demonstration",
           "steadiest_point",
           "static_pose", "measure_grasp", "tracking_quality", "gaps"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FilterConfig:
    """Noise model (units in the names) and outlier rule of the smoother."""

    pos_meas_std_m: float = 0.0004
    rot_meas_std_rad: float = np.radians(0.25)
    pos_accel_std_m_s2: float = 3.0  # white-acceleration process noise
    rot_accel_std_rad_s2: float = 30.0
    outlier_window_s: float = 0.075  # the rolling median's window
    outlier_pos_m: float = 0.006  # deviation from the rolling median that marks a spike
    outlier_rot_rad: float = np.radians(6.0)
    chart_s: float = 0.5  # orientation chart window
    bridge_gap_s: float = 0.1  # gaps longer than this are bridged: straight line and slerp between their ends
    warn_tracked_share: float = 0.7  # below this tracked share of the demonstration, a warning
    warn_gap_s: float = 0.3  # a gap longer than this in the demonstration, a warning

    def frames(self, seconds: float, dt: float, odd: bool = True) -> int:
        """``seconds`` as a number of frames at frame period ``dt`` (odd, for centred windows)."""
        n = max(1, int(round(seconds / dt)))
        return n + 1 - n % 2 if odd else n


@dataclass(frozen=True)
class AlignConfig:
    """Trimming and resampling of the aligned demonstration."""

    n_poses: int = 200  # poses of the aligned demonstration, evenly spaced in time
    # the object is idle (trimmed off the start and the end) below both speeds
    idle_speed_m_s: float = 0.004
    idle_ang_speed_rad_s: float = 0.05
    idle_margin_s: float = 0.25  # idle time kept before the motion starts and after it ends
    idle_window_s: float = 0.3  # speeds for idle detection are taken over this window (tremor averages out)
    min_duration_s: float = 0.5  # a shorter motion is refused
    min_frames: int = 20  # a motion with fewer tracked frames is refused


@dataclass(frozen=True)
class Demonstration:
    """The aligned demonstration: ``T_ref_obj`` (N, 4, 4) at ``times_s`` (N,), on the CSV's own time axis."""

    times_s: np.ndarray
    T_ref_obj: np.ndarray
    source: str
    moving_body: str
    reference_body: str
    T_mocap_ref: np.ndarray
    full_times_s: np.ndarray  # the filtered, untrimmed timeline (for plots)
    full_T_ref_obj: np.ndarray
    tracked_share: float = 1.0  # of the moving body's frames in the demonstration
    longest_gap_s: float = 0.0
    T_tool_object: np.ndarray | None = None  # the grasp, when measured from a tracked hand body

    def __len__(self) -> int:
        return len(self.times_s)


def _rts_1d(z: np.ndarray, dt: float, meas_std: float, accel_std: float) -> np.ndarray:
    """Constant-velocity RTS smoother for one coordinate; NaN = missing (predict only)."""
    kf = KalmanFilter(dim_x=2, dim_z=1)
    kf.F = np.array([[1.0, dt], [0.0, 1.0]])
    kf.H = np.array([[1.0, 0.0]])
    kf.R = np.array([[meas_std ** 2]])
    kf.Q = Q_discrete_white_noise(dim=2, dt=dt, var=accel_std ** 2)
    first = int(np.flatnonzero(np.isfinite(z))[0])
    kf.x = np.array([[z[first]], [0.0]])
    kf.P = np.diag([meas_std ** 2 * 4, 1.0])
    zs = [None if not np.isfinite(v) else np.array([[v]]) for v in z]
    mu, cov, _, _ = kf.batch_filter(zs)
    xs, _, _, _ = kf.rts_smoother(mu, cov)
    return xs[:, 0, 0]


def _spikes(X: np.ndarray, valid: np.ndarray, w: int, thr: float) -> np.ndarray:
    """Frames whose value deviates from the rolling median of valid neighbours by more than thr."""
    idx = np.flatnonzero(valid)
    bad = np.zeros(len(X), dtype=bool)
    if len(idx) < w:
        return bad
    h = w // 2
    V = X[idx]
    for k in range(len(idx)):
        lo, hi = max(0, k - h), min(len(idx), k + h + 1)
        med = np.median(V[lo:hi], axis=0)
        if np.linalg.norm(V[k] - med) > thr:
            bad[idx[k]] = True
    return bad


def filter_track(track: RigidBodyTrack, cfg: FilterConfig = FilterConfig()) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed poses (M, 4, 4) over the track's span from its first to last valid frame, and their times."""
    v = track.valid.copy()
    if v.sum() < 3:
        raise DemonstrationError(f"body {track.name!r} is tracked in only {int(v.sum())} frames")
    a, b = int(np.flatnonzero(v)[0]), int(np.flatnonzero(v)[-1]) + 1
    t = track.times_s[a:b]
    P = track.positions_m[a:b].copy()
    Q = quat_continuous(track.quaternions_xyzw[a:b], v[a:b])
    v = v[a:b]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    # outliers: position spikes, then orientation spikes (via rotation vectors relative to the first frame)
    w_out = cfg.frames(cfg.outlier_window_s, dt)
    v &= ~_spikes(P, v, w_out, cfg.outlier_pos_m)
    R = np.full((len(t), 3, 3), np.nan)
    R[v] = Rotation.from_quat(Q[v]).as_matrix()
    R0 = R[np.flatnonzero(v)[0]]
    rel = np.full((len(t), 3), np.nan)
    rel[v] = Rotation.from_matrix(np.einsum("ji,njk->nik", R0, R[v])).as_rotvec()
    v &= ~_spikes(np.nan_to_num(rel), v, w_out, cfg.outlier_rot_rad)
    n_rej = int(track.valid[a:b].sum() - v.sum())
    if n_rej:
        log.info("%s: rejected %d outlier frames", track.name, n_rej)
    # positions
    Pm = np.where(v[:, None], P, np.nan)
    Ps = np.stack([_rts_1d(Pm[:, k], dt, cfg.pos_meas_std_m, cfg.pos_accel_std_m_s2) for k in range(3)], axis=1)
    # orientations: overlapping charts centred on measured orientations
    n = len(t)
    W = max(5, cfg.frames(cfg.chart_s, dt))
    centers = list(range(0, n, W // 2)) + [n - 1]
    Rs = np.empty((n, 3, 3))
    vidx = np.flatnonzero(v)
    # each frame is smoothed in the chart of its nearest centre
    owner = np.argmin(np.abs(np.arange(n)[:, None] - np.array(centers)[None, :]), axis=1)
    for ci, c in enumerate(centers):
        members = np.flatnonzero(owner == ci)
        if len(members) == 0:
            continue
        lo, hi = max(0, c - W // 2 - 5), min(n, c + W // 2 + 6)
        cv = vidx[np.argmin(np.abs(vidx - c))]
        Rc = R[cv]
        seg_valid = v[lo:hi]
        if seg_valid.sum() < 2:  # inside a long gap: bridged below
            Rs[members] = R[vidx[np.argmin(np.abs(vidx[:, None] - members[None, :]), axis=0)]]
            continue
        phi = np.full((hi - lo, 3), np.nan)
        phi[seg_valid] = Rotation.from_matrix(np.einsum("ji,njk->nik", Rc, R[lo:hi][seg_valid])).as_rotvec()
        sm = np.stack([_rts_1d(phi[:, k], dt, cfg.rot_meas_std_rad, cfg.rot_accel_std_rad_s2) for k in range(3)], axis=1)
        Rs[members] = Rc @ Rotation.from_rotvec(sm[members - lo]).as_matrix()
    _bridge_gaps(t, v, Ps, Rs, cfg.frames(cfg.bridge_gap_s, dt, odd=False))
    T = np.repeat(np.eye(4)[None], n, axis=0)
    T[:, :3, :3] = Rs
    T[:, :3, 3] = Ps
    return t, T


def gaps(valid: np.ndarray) -> list[tuple[int, int]]:
    """``(first, end)`` frame indices of each run of untracked frames between tracked ones."""
    v = np.asarray(valid, dtype=bool)
    d = np.diff(np.r_[0, (~v).astype(int), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(a), int(b)) for a, b in zip(starts, ends) if a > 0 and b < len(v)]


def _bridge_gaps(t: np.ndarray, v: np.ndarray, P: np.ndarray, R: np.ndarray, min_frames: int) -> None:
    """Over each gap of at least ``min_frames``, positions on the straight line and orientations on the
    SO(3) geodesic (slerp) between the smoothed poses at the gap's ends (in place): a smoother left alone
    in a long gap extrapolates the hand's last velocity sideways, and an orientation chart with no
    measurement in it holds the last orientation and then jumps."""
    for a, b in gaps(v):
        if b - a < min_frames:
            continue
        i0, i1 = a - 1, b
        u = (t[a:b] - t[i0]) / (t[i1] - t[i0])
        P[a:b] = P[i0] + u[:, None] * (P[i1] - P[i0])
        R[a:b] = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([R[i0], R[i1]])))(u).as_matrix()


def static_pose(track: RigidBodyTrack) -> np.ndarray:
    """Robust pose of a body that should not move: median position, and the mean rotation (scipy's
    ``Rotation.mean``) of the orientations that lie within 3 robust deviations of a first mean."""
    v = track.valid
    if v.sum() == 0:
        raise DemonstrationError(f"reference body {track.name!r} is never tracked")
    P = np.median(track.positions_m[v], axis=0)
    rot = Rotation.from_quat(track.quaternions_xyzw[v])
    first = rot.mean()
    ang = (first.inv() * rot).magnitude()
    keep = ang <= max(3 * 1.4826 * np.median(ang), np.radians(0.5))
    q = rot[keep].mean().as_quat()
    spread = np.linalg.norm(track.positions_m[v] - P, axis=1)
    if np.median(spread) > 0.01:
        log.warning("reference body %r moves: median distance %.1f mm from its median pose", track.name,
                    np.median(spread) * 1000)
    return make_pose(Rotation.from_quat(q).as_matrix(), P)


def _resample(t: np.ndarray, T: np.ndarray, tn: np.ndarray) -> np.ndarray:
    out = np.repeat(np.eye(4)[None], len(tn), axis=0)
    for k in range(3):
        out[:, k, 3] = np.interp(tn, t, T[:, k, 3])
    out[:, :3, :3] = Slerp(t, Rotation.from_matrix(T[:, :3, :3]))(tn).as_matrix()
    return out


def align(take: Take, moving_body: str, reference_body: str, T_refbody_ref: np.ndarray = np.eye(4),
          fcfg: FilterConfig = FilterConfig(), acfg: AlignConfig = AlignConfig(), *,
          T_body_object: np.ndarray | None = None, T_body_reference: np.ndarray | None = None) -> Demonstration:
    """Filter the moving body, estimate the static reference, express the object in the reference frame,
    trim the idle ends and resample to ``acfg.n_poses`` poses. ``T_body_object``/``T_body_reference`` are the
    objects' frames in their rigid bodies' (the pivot offsets; identity by default)."""
    src = take.metadata.source_path
    for name, role in ((moving_body, "moving"), (reference_body, "reference")):
        if name not in take.bodies:
            raise DemonstrationError(f"{src}: no rigid body named {name!r} (the {role} body); bodies in the file: "
                                     f"{', '.join(take.body_names) or 'none'}")
    mov, ref = take.body(moving_body), take.body(reference_body)
    for name, tr, role in ((moving_body, mov, "moving"), (reference_body, ref, "reference")):
        if not tr.valid.any():
            raise DemonstrationError(f"{src}: the {role} body {name!r} is in the file but never tracked (0 of "
                                     f"{len(tr.valid)} frames)")
    if mov.valid.sum() < acfg.min_frames:
        raise DemonstrationError(f"{src}: {moving_body!r} is tracked in {int(mov.valid.sum())} frames; "
                                 f"at least {acfg.min_frames} are needed")
    tm, tr = mov.times_s[mov.valid], ref.times_s[ref.valid]
    if len(tr) == 0 or tm[-1] < tr[0] or tr[-1] < tm[0]:
        raise DemonstrationError(f"{src}: the tracked frames of {moving_body!r} and {reference_body!r} do not overlap")
    T_b_ref = np.eye(4) if T_body_reference is None else np.asarray(T_body_reference, dtype=float)
    T_mocap_ref = static_pose(ref) @ T_b_ref @ np.asarray(T_refbody_ref, dtype=float)
    t, T = filter_track(mov, fcfg)
    if T_body_object is not None:
        T = T @ np.asarray(T_body_object, dtype=float)
    T_ref = np.einsum("ij,njk->nik", inv_pose(T_mocap_ref), T)
    # idle trimming: displacement over a window, so that hand tremor does not count as motion
    h = max(1, int(round(acfg.idle_window_s / 2 / float(np.median(np.diff(t))))))
    lo_i, hi_i = np.clip(np.arange(len(t)) - h, 0, len(t) - 1), np.clip(np.arange(len(t)) + h, 0, len(t) - 1)
    span = t[hi_i] - t[lo_i]
    sp = np.linalg.norm(T_ref[hi_i, :3, 3] - T_ref[lo_i, :3, 3], axis=1) / span
    rel = np.einsum("nji,njk->nik", T_ref[lo_i, :3, :3], T_ref[hi_i, :3, :3])
    ang = np.linalg.norm(Rotation.from_matrix(rel).as_rotvec(), axis=1) / span
    fast = (sp > acfg.idle_speed_m_s) | (ang > acfg.idle_ang_speed_rad_s)
    # motion must persist for a whole window: one-sided windows and smoother transients at the ends
    # (or a bump of the table) do not start the demonstration
    run = np.convolve(fast.astype(float), np.ones(2 * h + 1), mode="same")
    moving = fast & (run >= 2 * h + 1 - 1e-9)
    if not moving.any():
        raise DemonstrationError(f"{src}: {moving_body!r} never moves (speed below {acfg.idle_speed_m_s * 1000:.0f} mm/s)")
    i0 = int(np.flatnonzero(moving)[0])
    i1 = int(np.flatnonzero(moving)[-1])
    t0 = max(t[0], t[i0] - acfg.idle_margin_s)
    t1 = min(t[-1], t[i1] + acfg.idle_margin_s)
    if t1 - t0 < acfg.min_duration_s:
        raise DemonstrationError(f"{src}: the demonstration moves for {t1 - t0:.2f} s; at least "
                                 f"{acfg.min_duration_s} s are needed")
    tn = np.linspace(t0, t1, acfg.n_poses)
    share, longest = tracking_quality(mov, t0, t1)
    if share < fcfg.warn_tracked_share or longest > fcfg.warn_gap_s:
        log.warning("%s: %r is tracked in %.0f %% of the demonstration's frames, its longest gap %.2f s: "
                    "poses in the gaps are interpolated; a cleaner take gives tighter constraints", src,
                    moving_body, 100 * share, longest)
    return Demonstration(times_s=tn, T_ref_obj=_resample(t, T_ref, tn), source=str(src), moving_body=moving_body,
                         reference_body=reference_body, T_mocap_ref=T_mocap_ref, full_times_s=t, full_T_ref_obj=T_ref,
                         tracked_share=round(share, 4), longest_gap_s=round(longest, 4))


def tracking_quality(track: RigidBodyTrack, t0: float, t1: float) -> tuple[float, float]:
    """The tracked share of ``track``'s frames between times t0 and t1, and its longest gap there (s)."""
    inside = (track.times_s >= t0) & (track.times_s <= t1)
    v = track.valid[inside]
    if not len(v):
        return 0.0, float(t1 - t0)
    ts = track.times_s[inside]
    longest = 0.0
    for a, b in gaps(v):
        longest = max(longest, float(ts[min(b, len(ts) - 1)] - ts[a - 1]))
    return float(v.mean()), longest


def steadiest_point(T_ref_obj: np.ndarray, step: int = 4) -> tuple[np.ndarray, float, float]:
    """The point of the object (its frame) whose demonstrated path bends least, off the object's dominant
    rotation axis (along it a point is not observable): (point (3,), its path's summed bend over the
    origin's, the total rotation in rad). A nut spun off its stud bends least on the stud's axis, its
    origin; a rigid body whose pivot sits beside that axis traces a helix, and the point found is then
    where the object's origin is in the body's frame. Bends are second differences of the path every
    ``step`` poses (the aligned demonstration's poses are close and noisy)."""
    T = np.asarray(T_ref_obj, dtype=float)[::step]
    if len(T) < 4:
        return np.zeros(3), 1.0, 0.0
    R, t = T[:, :3, :3], T[:, :3, 3]
    rel = Rotation.from_matrix(np.einsum("nji,njk->nik", R[:-1], R[1:])).as_rotvec()  # in the object frame
    rot = float(np.linalg.norm(rel, axis=1).sum())
    axis = rel.sum(axis=0)
    axis = axis / np.linalg.norm(axis) if np.linalg.norm(axis) > 1e-9 else np.zeros(3)
    d2R, d2t = R[2:] - 2 * R[1:-1] + R[:-2], t[2:] - 2 * t[1:-1] + t[:-2]
    scale = float(np.abs(d2R).max()) or 1.0
    A = np.r_[d2R.reshape(-1, 3), scale * axis[None]]
    p = np.linalg.lstsq(A, np.r_[-d2t.reshape(-1), 0.0], rcond=None)[0]
    bend0 = float(np.linalg.norm(d2t, axis=1).sum())
    bend = float(np.linalg.norm(d2R @ p + d2t, axis=1).sum())
    return p, (bend / bend0 if bend0 > 0 else 1.0), rot


def load_demonstration(task, path: Path | str | None = None, moving_body: str | None = None,
                       reference_body: str | None = None, fcfg: FilterConfig = FilterConfig(),
                       acfg: AlignConfig = AlignConfig(), spec=None, **read_kwargs) -> Demonstration:
    """Read a demo file and align it in the reference frame it was recorded in.

    Default: the task's own demonstration (its task file's ``[demo]``), which for a transfer task is its
    source task's, recorded relative to that task's reference frame (stud 0, compartment 0); the learned
    reference-frame constraints are then placed through the transfer task's own frame by the planner. A
    user's file (``path``) is taken as recorded for ``task`` itself, with the body names of the task file
    unless ``moving_body``/``reference_body`` are given. ``spec`` (a DemoSpec of ``task.more_demos``): a
    further demonstration, recorded like the first."""
    rec = task if path is not None else task.learn_task
    spec = task.learn_task.demo if spec is None else spec
    p = Path(path) if path is not None else spec.path
    try:
        take = mocap_io.read(p, **read_kwargs)
    except mocap_io.MocapFormatError as e:
        raise TakeFileError(str(e)) from e
    mov = moving_body or spec.moving_body
    demo = align(take, mov, reference_body or spec.reference_body, rec.T_refbody_ref, fcfg, acfg,
                 T_body_object=spec.T_body_object, T_body_reference=spec.T_body_reference)
    if spec.hand_body is None or task.T_tool_object is not None:
        return demo
    T = measure_grasp(take, mov, spec.hand_body, spec.T_body_object, spec.T_hand_tool,
                      demo.times_s[0], demo.times_s[-1])
    return dataclasses.replace(demo, T_tool_object=T)


def measure_grasp(take: Take, moving_body: str, hand_body: str, T_body_object: np.ndarray,
                  T_hand_tool: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """The grasp ``T_tool_object`` from a tracked hand: the mean, over the frames between t0 and t1 where
    both bodies are tracked, of the object's pose in the tool frame (``T_hand_tool`` in the hand body)."""
    src = take.metadata.source_path
    if hand_body not in take.bodies:
        raise DemonstrationError(f"{src}: no rigid body named {hand_body!r} (the hand body); bodies in the file: "
                                 f"{', '.join(take.body_names)}")
    hand, mov = take.body(hand_body), take.body(moving_body)
    n = min(len(hand.times_s), len(mov.times_s))
    both = hand.valid[:n] & mov.valid[:n] & (mov.times_s[:n] >= t0) & (mov.times_s[:n] <= t1)
    if both.sum() < 10:
        raise DemonstrationError(f"{src}: the hand body {hand_body!r} and {moving_body!r} are tracked together "
                                 f"in {int(both.sum())} frames of the demonstration; at least 10 are needed")
    Th = pose_from_pq(hand.positions_m[:n][both], hand.quaternions_xyzw[:n][both])
    To = pose_from_pq(mov.positions_m[:n][both], mov.quaternions_xyzw[:n][both])
    rel = inv_pose(Th @ np.asarray(T_hand_tool)) @ To @ np.asarray(T_body_object)
    spread = np.linalg.norm(rel[:, :3, 3] - np.median(rel[:, :3, 3], axis=0), axis=1)
    if np.median(spread) > 0.005:
        log.warning("%s: the object moves in the hand by %.1f mm (median): the grasp is its mean pose", src,
                    1000 * float(np.median(spread)))
    return make_pose(Rotation.from_matrix(rel[:, :3, :3]).mean().as_matrix(), np.median(rel[:, :3, 3], axis=0))
