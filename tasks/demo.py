"""Reproducible synthetic human demonstrations, written as OptiTrack Motive 1.23 CSV (120 Hz, mm, Y-up).

There is no mocap studio here, so each paper task's demonstration is synthesised the way a person moves:
a few moves through the passage (straight strokes, re-grips with pauses, the nut turned about the stud
while it comes off) and a curved carry, each a minimum-jerk piece with a random duration; idle time at
both ends; 8-12 Hz hand tremor; slow drift; a few slight-collision episodes (as real demonstrations
have, paper Section 4.2); mocap marker noise and occlusion gaps. The reference body (hub or shelf) is
tracked too, static and noisy. The mocap world is Y-up and placed arbitrarily relative to the simulated
world. The generator's ground truth goes to ``demo_truth.json``.
"""
from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from mocap_io import RigidBodyTrack, Take, TakeMetadata, write_motive
from mocap_io.transforms import (axis_angle_matrix, make_pose, matrix_to_rotvec, pose_from_pq, pq_from_pose,
                                 rotvec_to_matrix, translation)
from .catalog import PAPER_TASKS, get_task
from .objects import CupDims, HubDims, LugNutDims, ShelfDims, WheelDims
from .task import Task

__all__ = ["DemoConfig", "SyntheticDemo", "synthesize_demo", "write_demo", "min_jerk", "DEMO_SEEDS", "demo_goal", "demo_start",
           "TIRE_DEMO_CARRY_M", "PassageExit", "passage_exit", "generator_clearance_m"]

log = logging.getLogger(__name__)

#: the seeds of the committed demonstrations
DEMO_SEEDS = {"unhang_tire": 101, "hang_tire": 102, "remove_nut": 103, "insert_nut": 104, "retrieve_cup": 105}


_HUB, _NUT, _WHEEL, _SHELF, _CUP = HubDims(), LugNutDims(), WheelDims(), ShelfDims(), CupDims()


@dataclass(frozen=True)
class PassageExit:
    """The generator's ground truth of where the object becomes free: coordinate ``axis`` (0=x, 1=y, 2=z) of
    the object's origin in the reference frame crosses ``value_m``; ``free_side`` is +1 if free above the
    value, -1 if below. (The learner finds this from the demonstration; only the generator knows it.)"""

    axis: int
    value_m: float
    free_side: int = 1

    def is_free(self, T_ref_obj: np.ndarray) -> np.ndarray:
        return self.free_side * (np.asarray(T_ref_obj)[..., self.axis, 3] - self.value_m) > 0


def passage_exit(task: Task) -> PassageExit:
    """Where the built-in task's object becomes free, from the dimensions in :mod:`tasks.objects`."""
    kind = task.moving.name
    if kind == "lug_nut":
        return PassageExit(2, _HUB.stud_length + _NUT.height / 2, +1)
    if kind == "wheel":
        return PassageExit(2, _HUB.stud_length, +1)
    if kind == "cup":
        return PassageExit(0, -_CUP.radius, -1)
    raise ValueError(f"the demonstration generator knows no passage of a {kind!r}")


def generator_clearance_m(task: Task) -> float:
    """The built-in object's tightest clearance from the dimensions (the cup: 1 mm over the board)."""
    kind = task.moving.name
    if kind == "lug_nut":
        return _NUT.radial_clearance(_HUB)
    if kind == "wheel":
        return _WHEEL.radial_clearance(_HUB)
    if kind == "cup":
        return min((_SHELF.width - 2 * _CUP.radius) / 2, _SHELF.height - _CUP.height - 0.001, 0.001)
    raise ValueError(f"the demonstration generator knows no clearance of a {kind!r}")


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on [0, 1]."""
    t = np.clip(tau, 0.0, 1.0)
    return t ** 3 * (10 - 15 * t + 6 * t ** 2)


@dataclass(frozen=True)
class Move:
    """One move of the script: to ``T_ref_target`` along a line (passage) or a curve (free space), in
    ``strokes`` pieces separated by short pauses, turning ``spin_rad`` about the reference z axis."""

    T_ref_target: np.ndarray
    duration_s: tuple
    shape: str = "line"
    strokes: int = 1
    spin_rad: float = 0.0
    engaged: bool = False  # inside the passage (slight-collision episodes happen here)


@dataclass(frozen=True)
class DemoConfig:
    """Realism parameters (units in the names). Defaults: tremor 8-12 Hz and sub-mm,
    marker noise ~0.3 mm / ~0.2 deg, gaps of 3-30 frames."""

    rate_hz: float = 120.0
    idle_s: tuple = (0.8, 1.6)
    pause_s: tuple = (0.2, 0.7)
    tremor_hz: tuple = (8.0, 12.0)
    tremor_pos_m: float = 0.0002  # per component of 3 sinusoids
    tremor_rot_rad: float = np.radians(0.04)
    drift_pos_m: float = 0.0003
    marker_noise_pos_m: float = 0.0003
    marker_noise_rot_rad: float = np.radians(0.2)
    n_gaps: tuple = (4, 7)
    gap_frames: tuple = (3, 30)
    n_collision_episodes: int = 2
    collision_depth_m: tuple = (0.0001, 0.0004)  # beyond the clearance
    curve_bulge_m: tuple = (0.02, 0.06)
    wobble_rot_rad: float = np.radians(4.0)  # slow tilting of a carried object once it is free
    wobble_hz: tuple = (0.2, 0.6)
    wobble_distance_m: float = 0.05  # the sway grows to full over this distance beyond the passage mouth


#: how much farther along the axle than the task's goal (unhang) or start (hang) the person carries the
#: wheel (m): the robot's task ends (starts) 11 cm beyond the studs' tips, where the exploration's samples
#: still reach them (93-98 % feasible, about the 95 % free threshold); a person moves the wheel well clear,
#: so the demonstration ends (starts) in free space on every learning seed. (The planner failed on the
#: carried hang demo until its task-space joins kept the arm's posture: the trees met in pose with the
#: elbow in two postures.)
TIRE_DEMO_CARRY_M = 0.10


def demo_goal(task: Task) -> np.ndarray:
    """T_ref_goal of a paper task's demonstration (it starts at the task's start): the task's own, except
    that the unhang demonstration ends ``TIRE_DEMO_CARRY_M`` farther from the hub."""
    if task.name == "unhang_tire":
        return translation([0, 0, TIRE_DEMO_CARRY_M]) @ task.T_ref_goal
    return task.T_ref_goal


def demo_start(task: Task) -> np.ndarray:
    """T_ref_start of a paper task's demonstration: the task's own, except that the hang demonstration
    starts ``TIRE_DEMO_CARRY_M`` farther from the hub (the person brings the wheel from free space)."""
    if task.name == "hang_tire":
        return translation([0, 0, TIRE_DEMO_CARRY_M]) @ task.T_ref_start
    return task.T_ref_start


def _script(task: Task) -> list[Move]:
    z_exit = passage_exit(task).value_m
    if task.name == "remove_nut":
        return [Move(translation([0, 0, z_exit + 0.006]), (3.0, 4.5), "line", 3, 2.5 * np.pi, True),
                Move(task.T_ref_goal, (1.6, 2.4), "curve")]
    if task.name == "insert_nut":
        pre = make_pose(axis_angle_matrix([1, 0.4, 0], np.radians(2.0)), [0.0008, -0.0005, z_exit + 0.016])
        return [Move(pre, (1.6, 2.4), "curve"),
                Move(translation([0, 0, z_exit + 0.002]), (0.6, 1.0), "line"),
                Move(task.T_ref_goal, (3.0, 4.5), "line", 3, -2.5 * np.pi, True)]
    if task.name == "unhang_tire":
        return [Move(translation([0, 0, z_exit + 0.006]), (1.6, 2.6), "line", 2, 0.0, True),
                Move(demo_goal(task), (1.8, 2.8), "curve")]
    if task.name == "hang_tire":
        pre = make_pose(axis_angle_matrix([0.3, 1, 0], np.radians(1.5)), [0.001, 0.0008, z_exit + 0.014])
        return [Move(pre, (1.6, 2.6), "curve"),
                Move(translation([0, 0, z_exit + 0.002]), (0.6, 1.0), "line"),
                Move(task.T_ref_goal, (1.6, 2.6), "line", 2, 0.0, True)]
    if task.name == "retrieve_cup":
        return [Move(translation([z_exit - 0.012, 0, 0.003]), (1.6, 2.6), "line", 2, 0.0, True),
                Move(task.T_ref_goal, (1.6, 2.6), "curve")]
    raise ValueError(f"no demonstration script for {task.name!r} (paper tasks: {', '.join(PAPER_TASKS)})")


def _interp_piece(T0: np.ndarray, T1: np.ndarray, s: np.ndarray, spin: float, ctrl: np.ndarray | None) -> np.ndarray:
    """Poses along one piece at path parameters s (N,) in [0, 1]."""
    R0, R1 = T0[:3, :3], T1[:3, :3]
    R1p = axis_angle_matrix([0, 0, 1], -spin) @ R1 if spin else R1
    w = matrix_to_rotvec(R0.T @ R1p)
    out = np.empty((len(s), 4, 4))
    p0, p1 = T0[:3, 3], T1[:3, 3]
    for i, si in enumerate(s):
        R = R0 @ rotvec_to_matrix(si * w)
        if spin:
            R = axis_angle_matrix([0, 0, 1], spin * si) @ R
        if ctrl is None:
            p = p0 + si * (p1 - p0)
        else:  # quadratic Bezier through a control point: a person's curved carry
            p = (1 - si) ** 2 * p0 + 2 * (1 - si) * si * ctrl + si ** 2 * p1
        out[i] = make_pose(R, p)
    return out


@dataclass(frozen=True)
class SyntheticDemo:
    """A synthesised demonstration: the take as recorded and the generator's ground truth."""

    take: Take
    truth: dict


def _noiseless_path(task, cfg: DemoConfig, rng: np.random.Generator):
    """The scripted path: idle, the moves (strokes with pauses between them), idle. Returns the poses
    (n, 4, 4) in the reference frame, the engaged spans and the frame where each move ends."""
    moves = _script(task)
    T_cur = demo_start(task)
    poses = [T_cur[None]]
    engaged_spans, phase_marks = [], []
    n_idle = int(rng.uniform(*cfg.idle_s) * cfg.rate_hz)
    poses.append(np.repeat(T_cur[None], n_idle, axis=0))
    count = 1 + n_idle
    for mv in moves:
        dur = rng.uniform(*mv.duration_s)
        ctrl = None
        if mv.shape == "curve":
            p0, p1 = T_cur[:3, 3], mv.T_ref_target[:3, 3]
            d = p1 - p0
            perp = np.cross(d, rng.normal(size=3))
            perp /= np.linalg.norm(perp)
            ctrl = (p0 + p1) / 2 + perp * rng.uniform(*cfg.curve_bulge_m)
        # strokes: split s in uneven parts with pauses in between
        cuts = np.sort(rng.uniform(0.2, 0.8, mv.strokes - 1)) if mv.strokes > 1 else np.array([])
        bounds = np.r_[0.0, cuts, 1.0]
        start_count = count
        for k in range(len(bounds) - 1):
            n = max(2, int(dur * (bounds[k + 1] - bounds[k]) * cfg.rate_hz))
            s = bounds[k] + (bounds[k + 1] - bounds[k]) * min_jerk(np.arange(1, n + 1) / n)
            piece = _interp_piece(T_cur, mv.T_ref_target, s, mv.spin_rad, ctrl)
            poses.append(piece)
            count += n
            if k < len(bounds) - 2 or mv is not moves[-1]:
                npause = int(rng.uniform(*cfg.pause_s) * cfg.rate_hz)
                poses.append(np.repeat(piece[-1:], npause, axis=0))
                count += npause
        if mv.engaged:
            engaged_spans.append((start_count, count))
        phase_marks.append(count)
        T_cur = mv.T_ref_target
    n_idle = int(rng.uniform(*cfg.idle_s) * cfg.rate_hz)
    poses.append(np.repeat(T_cur[None], n_idle, axis=0))
    return np.concatenate(poses), engaged_spans, phase_marks


def _tremor_and_drift(t: np.ndarray, cfg: DemoConfig, rng: np.random.Generator):
    """The hand's tremor (position and rotation) and its slow drift (position), in the reference frame."""
    n = len(t)
    dp = np.zeros((n, 3))
    dr = np.zeros((n, 3))
    for _ in range(3):
        f = rng.uniform(*cfg.tremor_hz, size=3)
        ph = rng.uniform(0, 2 * np.pi, size=3)
        env = 0.6 + 0.4 * np.sin(2 * np.pi * rng.uniform(0.1, 0.4) * t + rng.uniform(0, 6.3))[:, None]
        dp += cfg.tremor_pos_m * env * np.sin(2 * np.pi * f * t[:, None] + ph)
        f = rng.uniform(*cfg.tremor_hz, size=3)
        dr += cfg.tremor_rot_rad * env * np.sin(2 * np.pi * f * t[:, None] + rng.uniform(0, 6.3, size=3))
    walk = np.cumsum(rng.normal(size=(n, 3)), axis=0)
    k = int(cfg.rate_hz * 1.5)
    kern = np.hanning(2 * k + 1)
    kern /= kern.sum()
    walk = np.stack([np.convolve(np.pad(walk[:, i], k, mode="edge"), kern, "valid") for i in range(3)], axis=1)
    walk -= walk.mean(axis=0)
    walk *= cfg.drift_pos_m / max(np.abs(walk).max(), 1e-12)
    return dp + walk, dr


def _collision_episodes(task, path: np.ndarray, t: np.ndarray, engaged_spans, dp: np.ndarray, cfg: DemoConfig,
                        rng: np.random.Generator, clearance_m: float):
    """Slight-collision episodes in the last engaged span: the object pressed against the passage's wall
    for a moment (added to ``dp`` in place). Returns the episodes (for the truth file) and their frames."""
    n = len(path)
    episodes, pushed = [], []
    passage = passage_exit(task)
    axis = passage.axis
    for (a, b) in engaged_spans:
        inside = [i for i in range(a, b) if not passage.is_free(path[i])]
        if (a, b) != engaged_spans[-1] or len(inside) < 10:
            continue
        lo_i, hi_i = int(0.15 * len(inside)), int(0.85 * len(inside))
        for _ in range(cfg.n_collision_episodes):
            c = inside[int(rng.integers(lo_i, hi_i))]
            half = int(rng.uniform(0.06, 0.12) * cfg.rate_hz)
            # flat-topped (Tukey) window: pressed against the wall for a moment, not a one-frame spike
            u = np.linspace(-1.0, 1.0, 2 * half + 1)
            win = np.where(np.abs(u) < 0.5, 1.0, 0.5 * (1 + np.cos(np.pi * (np.abs(u) - 0.5) / 0.5)))
            if task.moving.name == "cup":  # pressed into the shelf board
                direction = np.array([0.0, 0.0, -1.0])
                amp = path[c, 2, 3] + rng.uniform(*cfg.collision_depth_m)
            else:  # pushed sideways against the stud(s)
                ang = rng.uniform(0, 2 * np.pi)
                direction = np.zeros(3)
                direction[(axis + 1) % 3], direction[(axis + 2) % 3] = np.cos(ang), np.sin(ang)
                amp = clearance_m + rng.uniform(*cfg.collision_depth_m)
            lo, hi = max(0, c - half), min(n, c + half + 1)
            dp[lo:hi] += (amp * win[lo - (c - half):hi - (c - half)])[:, None] * direction
            episodes.append({"time_s": float(t[c]), "offset_m": float(amp)})
            pushed.append(c)
    return episodes, pushed


def _wobble(task, path: np.ndarray, t: np.ndarray, dr: np.ndarray, cfg: DemoConfig, rng: np.random.Generator) -> None:
    """A carried object sways slowly about every axis while the hand moves it, growing with the distance
    beyond the passage mouth (none inside the passage or at rest); added to ``dr`` in place."""
    passage = passage_exit(task)
    beyond = passage.free_side * (path[:, passage.axis, 3] - passage.value_m)
    near = np.clip(beyond / cfg.wobble_distance_m, 0.0, 1.0)
    speed = np.r_[0.0, np.linalg.norm(np.diff(path[:, :3, 3], axis=0), axis=1)] * cfg.rate_hz
    w = int(0.5 * cfg.rate_hz)
    moving = np.clip(np.convolve(speed, np.ones(w) / w, mode="same") / 0.05, 0.0, 1.0)  # full sway at 5 cm/s
    ramp = near * moving
    for k in range(3):
        f = rng.uniform(*cfg.wobble_hz)
        dr[:, k] += ramp * cfg.wobble_rot_rad * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi))


def _occlusion_gaps(n: int, pushed: list, cfg: DemoConfig, rng: np.random.Generator):
    """Tracking gaps of the moving body, apart from each other and from the collision episodes (the
    demonstration must show them). Returns its valid mask (n,) and the gaps as (start, length)."""
    valid = np.ones(n, dtype=bool)
    gaps = []
    for _ in range(int(rng.integers(cfg.n_gaps[0], cfg.n_gaps[1] + 1))):
        L = int(rng.integers(cfg.gap_frames[0], cfg.gap_frames[1] + 1))
        for _try in range(50):  # separate gaps (merged ones would be longer than a real occlusion here)
            s0 = int(rng.integers(int(0.05 * n), n - L - int(0.05 * n)))
            if valid[max(0, s0 - 10):s0 + L + 10].all() and not any(s0 - 10 <= c < s0 + L + 10 for c in pushed):
                break
        else:
            continue
        valid[s0:s0 + L] = False
        gaps.append((s0, L))
    return valid, gaps


def _mocap_take(task, task_name: str, T_ref_obj_true: np.ndarray, t: np.ndarray, pushed: list, cfg: DemoConfig,
                rng: np.random.Generator):
    """The Motive take a capture would give: a Z-up lab frame placed at random (written Y-up by
    write_motive), marker noise, occlusion gaps. Returns the take, ``T_lab_refbody`` and the gaps."""
    n = len(t)
    yaw = rng.uniform(-np.pi, np.pi)
    T_lab_sim = make_pose(axis_angle_matrix([0, 0, 1], yaw), [rng.uniform(-2, 2), rng.uniform(-2, 2), 0.0])
    T_lab_refbody = T_lab_sim @ task.T_world_refbody
    T_lab_obj = T_lab_refbody @ task.T_refbody_ref @ T_ref_obj_true

    def measured(T_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = len(T_true)
        P = T_true[:, :3, 3] + rng.normal(scale=cfg.marker_noise_pos_m, size=(m, 3))
        noise = rotvec_to_matrix(rng.normal(scale=cfg.marker_noise_rot_rad / np.sqrt(3), size=(m, 3)))
        R = np.einsum("nij,njk->nik", T_true[:, :3, :3], noise)
        _, Q = pq_from_pose(_make_pose_batch(R, P))
        return P, Q

    P_obj, Q_obj = measured(T_lab_obj)
    P_ref, Q_ref = measured(np.repeat(T_lab_refbody[None], n, axis=0))
    valid_obj, gaps = _occlusion_gaps(n, pushed, cfg, rng)
    valid_ref = np.ones(n, dtype=bool)
    s0 = int(rng.integers(n // 4, 3 * n // 4))
    valid_ref[s0:s0 + int(rng.integers(5, 12))] = False
    frames = np.arange(n)
    err = lambda: rng.uniform(0.0002, 0.0006, n)  # noqa: E731
    bodies = {}
    for name, P, Q, v, bid in ((task.mocap_moving_name, P_obj, Q_obj, valid_obj, "1"),
                               (task.mocap_reference_name, P_ref, Q_ref, valid_ref, "2")):
        bodies[name] = RigidBodyTrack(name=name, frames=frames, times_s=t, positions_m=np.where(v[:, None], P, np.nan),
                                      quaternions_xyzw=np.where(v[:, None], Q, np.nan), valid=v,
                                      mean_marker_error_m=np.where(v, err(), np.nan), body_id=bid)
    take = Take(bodies=bodies, metadata=TakeMetadata(format="motive", version="1.23", take_name=f"{task_name} demo",
                                                     capture_rate_hz=cfg.rate_hz, export_rate_hz=cfg.rate_hz,
                                                     units="mm", up_axis="y"))
    return take, T_lab_refbody, gaps


def _pose_rows(T: np.ndarray) -> list:
    return [np.r_[pq_from_pose(X)[0], pq_from_pose(X)[1]].round(7).tolist() for X in T]


def synthesize_demo(task_name: str, seed: int, cfg: DemoConfig = DemoConfig(), task: Task | None = None,
                    clearance_m: float | None = None) -> SyntheticDemo:
    """Synthesise the demonstration of a paper task (``remove_nut``, ...) with ``seed``: the scripted path,
    the hand's tremor, drift, slight collisions and sway, then the capture (lab frame, noise, gaps).
    ``task`` replaces the built-in task of that name (a variant of its geometry), ``clearance_m`` the
    built-in object's clearance, against which the slight collisions press."""
    task = get_task(task_name) if task is None else task
    if not task.is_paper_task:
        raise ValueError(f"{task_name} is a transfer task: it learns from {task.demo_task}'s demonstration")
    rng = np.random.default_rng(seed)
    dt = 1.0 / cfg.rate_hz
    path, engaged_spans, phase_marks = _noiseless_path(task, cfg, rng)
    n = len(path)
    t = np.arange(n) * dt
    dp, dr = _tremor_and_drift(t, cfg, rng)
    episodes, pushed = _collision_episodes(task, path, t, engaged_spans, dp, cfg, rng,
                                           generator_clearance_m(task) if clearance_m is None else clearance_m)
    _wobble(task, path, t, dr, cfg, rng)
    rel = np.repeat(np.eye(4)[None], n, axis=0)
    for i in range(n):
        rel[i] = make_pose(rotvec_to_matrix(dr[i]), dp[i])
    T_ref_obj_true = np.einsum("nij,njk->nik", path, rel)
    T_ref_obj_true[:, :3, 3] = path[:, :3, 3] + dp  # translation offsets in the reference frame
    take, T_lab_refbody, gaps = _mocap_take(task, task_name, T_ref_obj_true, t, pushed, cfg, rng)
    # ---- ground truth
    passage = passage_exit(task)
    free = passage.is_free(path)
    flips = np.flatnonzero(free[1:] != free[:-1])
    if len(flips) != 1:
        raise RuntimeError(f"{task_name}: the noiseless path crosses the passage mouth {len(flips)} times")
    truth = {
        "task": task_name, "seed": int(seed), "rate_hz": cfg.rate_hz, "passage_time_s": float(t[flips[0]] + dt / 2),
        "passage": {"axis": passage.axis, "value_m": passage.value_m, "free_side": passage.free_side,
                    "crossing": "leaves" if free[-1] else "enters"},
        "moving_body": task.mocap_moving_name, "reference_body": task.mocap_reference_name,
        "T_mocapZup_refbody": T_lab_refbody.tolist(), "T_refbody_ref": task.T_refbody_ref.tolist(),
        "mocap_world": "Z-up lab frame shown here; the CSV is written Y-up (Motive default)",
        "phase_end_times_s": [float(t[min(m, n - 1)]) for m in phase_marks],
        "engaged_spans_s": [[float(t[a]), float(t[min(b, n - 1)])] for a, b in engaged_spans],
        "collision_episodes": episodes, "occlusion_gaps_frames": [[int(a), int(b)] for a, b in gaps],
        "noiseless_path": {"times_s": t.tolist(), "columns": "x y z qx qy qz qw (reference frame, metres)",
                           "poses": _pose_rows(path)},
        "true_path": {"columns": "x y z qx qy qz qw: the hand's motion (with tremor, drift, wobble, pushes), "
                                 "before marker noise", "times_s": "as noiseless_path", "poses": _pose_rows(T_ref_obj_true)},
    }
    return SyntheticDemo(take=take, truth=truth)


def _make_pose_batch(R: np.ndarray, P: np.ndarray) -> np.ndarray:
    T = np.zeros((len(R), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = P
    T[:, 3, 3] = 1.0
    return T


def write_demo(task_name: str, out_dir: Path, seed: int | None = None, cfg: DemoConfig = DemoConfig()) -> tuple[Path, Path]:
    """Synthesise and write ``demo.csv`` (Motive 1.23, 120 Hz, mm, Y-up) and ``demo_truth.json``."""
    seed = DEMO_SEEDS[task_name] if seed is None else seed
    demo = synthesize_demo(task_name, seed, cfg)
    out_dir = Path(out_dir)
    csv_path = write_motive(demo.take, out_dir / "demo.csv", version="1.23", units="mm", up="y",
                            capture_start_time="2026-12-01 10.15.42.250 AM")
    truth_path = atomic_write_text(out_dir / "demo_truth.json", json.dumps(demo.truth, separators=(",", ":")))
    return csv_path, truth_path


def noiseless_path(truth: dict, which: str = "noiseless_path") -> tuple[np.ndarray, np.ndarray]:
    """(times (N,), T_ref_obj (N, 4, 4)) of a demo_truth.json's noiseless path (or ``"true_path"``: the
    hand's actual motion before marker noise)."""
    arr = np.array(truth[which]["poses"])
    return np.array(truth["noiseless_path"]["times_s"]), pose_from_pq(arr[:, :3], arr[:, 3:])
