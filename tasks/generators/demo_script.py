"""The scripted path of a paper task's synthetic demonstration: a few minimum-jerk moves through the passage
(straight strokes, re-grips with pauses, the nut turned about the stud while it comes off) and a curved
carry, each with a random duration, with idle time at both ends; and where the passage's mouth is."""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mocap_io import Take
from mocap_io.transforms import (axis_angle_matrix, make_pose, matrix_to_rotvec, rotvec_to_matrix, translation)
from tasks.catalog import PAPER_TASKS
from tasks.objects import CupDims, HubDims, LugNutDims, ShelfDims, WheelDims
from tasks.task import Task

__all__ = ["DemoConfig", "SyntheticDemo", "min_jerk", "demo_goal", "demo_start", "TIRE_DEMO_CARRY_M", "PassageExit",
           "passage_exit", "generator_clearance_m", "noiseless_script_path"]

log = logging.getLogger(__name__)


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
    if task.name == "hang_tire":  # lined up with the goal's studs (a goal turned by a stud: the next one)
        G = make_pose(task.T_ref_goal[:3, :3])
        pre = G @ make_pose(axis_angle_matrix([0.3, 1, 0], np.radians(1.5)), [0.001, 0.0008, z_exit + 0.014])
        return [Move(pre, (1.6, 2.6), "curve"),
                Move(G @ translation([0, 0, z_exit + 0.002]), (0.6, 1.0), "line"),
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


def noiseless_script_path(task, cfg: DemoConfig, rng: np.random.Generator):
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


