"""The verdict of a run: when the arm counts as jammed (with the numbers it reports), which checks a finished
run fails, and the metrics it reports. The rules are in ``docs/execution.md``."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import rotation_angle
from pipeline.execution.config import ExecConfig, ExecutionMetrics
from pipeline.execution.monitor import Monitor
from pipeline.execution.rig import Rig, object_pose

__all__ = ["RunEnd", "check_jam", "held_off", "pose_error", "verdict", "metrics"]


def mm_from_goal(task, rig: Rig) -> float:
    """How far (mm) the object's origin is from the goal's, in the executed world."""
    return 1000 * float(np.linalg.norm(object_pose(rig)[:3, 3] - task.T_world_goal[:3, 3]))


def held_off(task, cfg: ExecConfig, mon: Monitor, goal_err) -> str:
    """The jam of an object that the trajectory brought to its end off its goal, pressed against the scene
    (the compliance took up the push, so the arm was never held back); else ""."""
    mm, deg = goal_err[0] * 1000, goal_err[1]
    touching = mon.last_force > 0.0 or mon.last_pen > 0.0
    if not touching or (mm <= cfg.goal_tol_m * 1000 and deg <= cfg.goal_tol_deg):
        return ""
    return (f"the {task.moving.name} ended {mm:.1f} mm / {deg:.1f} deg off its goal, held there by the "
            f"{mon.last_pen_body or 'scene'} ({mon.last_force:.0f} N of contact force): the arm stopped there")


def _pressed_in(task, mon: Monitor, rig: Rig, cfg: ExecConfig) -> str:
    left_mm = mm_from_goal(task, rig)
    return (f"the {task.moving.name} pressed {1000 * mon.last_pen:.2f} mm into the {mon.last_pen_body} "
            f"{left_mm:.0f} mm before the goal with {mon.last_force:.0f} N of contact force (more than "
            f"{1000 * cfg.jam_penetration_m:.1f} mm): the arm stopped")


def _jam_reason(task, mon: Monitor, rig: Rig, cfg: ExecConfig, jam_steps: int) -> str:
    """The reason a jam gives, with its numbers, once it has lasted ``jam_time_s``; else ""."""
    if jam_steps < max(1, int(round(cfg.jam_time_s * cfg.physics_hz))):
        return ""
    left_mm = mm_from_goal(task, rig)
    if mon.last_lag > cfg.jam_lag_m:
        return (f"the {task.moving.name} met the {task.reference.name} {left_mm:.0f} mm before the goal with "
                f"{mon.last_force:.0f} N of contact force, held {1000 * mon.last_lag:.1f} mm back from where the "
                f"arm was taking it (more than {1000 * cfg.jam_lag_m:.0f} mm for {cfg.jam_time_s:.2f} s): "
                f"the arm stopped")
    return (f"the arm fell {mon.last_track:.3f} rad behind its command {left_mm:.0f} mm before the goal (more than "
            f"{cfg.jam_tracking_rad:.3f} rad for {cfg.jam_time_s:.2f} s): the arm stopped")


def pose_error(T: np.ndarray, T_goal: np.ndarray) -> tuple[float, float]:
    return (float(np.linalg.norm(T[:3, 3] - T_goal[:3, 3])),
            float(np.degrees(rotation_angle(T[:3, :3].T @ T_goal[:3, :3]))))


def _displacement(body, T: np.ndarray, T_goal: np.ndarray) -> float:
    """The farthest (m) any vertex of ``body``'s convex pieces is between poses ``T`` and ``T_goal``."""
    P = np.concatenate([np.asarray(p, dtype=float) for p in body.pieces])
    D = T[:3, :3] - T_goal[:3, :3]
    return float(np.linalg.norm(P @ D.T + (T[:3, 3] - T_goal[:3, 3]), axis=1).max())


def verdict(task, cfg: ExecConfig, m: ExecutionMetrics) -> list[str]:
    """Every failed check, as one clause each (none: success)."""
    if m.jam:  # the arm stopped short: the jam's own numbers say where
        return [m.jam]
    fails = []
    if m.goal_error_mm > cfg.goal_tol_m * 1000 or m.goal_error_deg > cfg.goal_tol_deg:
        fails.append(f"object {m.goal_error_mm:.1f} mm / {m.goal_error_deg:.1f} deg from the goal "
                     f"(tolerance {cfg.goal_tol_m * 1000:.0f} mm / {cfg.goal_tol_deg:.0f} deg)")
    if m.rest_displacement_mm is not None and m.rest_displacement_mm > cfg.rest_tol_m * 1000:
        fails.append(f"after release a point of the object moved {m.rest_displacement_mm:.1f} mm from where it was "
                     f"let go and from the goal (tolerance {cfg.rest_tol_m * 1000:.0f} mm; it rests "
                     f"{m.rest_error_mm:.1f} mm / {m.rest_error_deg:.1f} deg from the goal)")
    if m.max_penetration_mm > cfg.max_penetration_m * 1000:
        fails.append(f"the object penetrated the scene {m.max_penetration_mm:.2f} mm (more than "
                     f"{cfg.max_penetration_m * 1000:.1f} mm)")
    if m.arm_scene_contact_steps:
        fails.append(f"the arm touched the scene in {m.arm_scene_contact_steps} physics steps")
    if m.max_tilt_deg is not None and m.max_tilt_deg > task.tilt_limit_deg:
        fails.append(f"the {task.moving.name} tilted {m.max_tilt_deg:.1f} deg > {task.tilt_limit_deg:.0f} deg")
    return fails


@dataclass(frozen=True)
class RunEnd:
    """How a run ended: the goal error (m, deg) measured when the settling ended (None: measure it at
    ``T_end``), where the object ended and where it was let go (None: it was not), the trajectory's
    duration, the physics steps run, the loop's wall time, and whether the object was released."""

    goal_err: tuple | None
    T_end: np.ndarray
    T_put: np.ndarray | None
    trajectory_s: float
    n_steps: int
    wall_s: float
    released: bool


def metrics(task, cfg: ExecConfig, rig: Rig, mon: Monitor, end: RunEnd) -> ExecutionMetrics:
    """What the run measured, in the units of :class:`ExecutionMetrics`."""
    goal_err = pose_error(end.T_end, task.T_world_goal) if end.goal_err is None else end.goal_err
    rest = pose_error(end.T_end, task.T_world_goal) if end.released else None
    disp = (min(_displacement(task.moving, end.T_end, end.T_put),
                _displacement(task.moving, end.T_end, task.T_world_goal)) if end.released else None)
    tilt = task.tilt_limit_deg is not None
    return ExecutionMetrics(
        trajectory_s=round(end.trajectory_s, 3), simulated_s=round(end.n_steps * (1.0 / cfg.physics_hz), 3),
        wall_s=round(end.wall_s, 2), physics_hz=cfg.physics_hz, max_tracking_error_rad=round(mon.max_track, 5),
        goal_error_mm=round(goal_err[0] * 1000, 3), goal_error_deg=round(goal_err[1], 3),
        max_penetration_mm=round(max(mon.pen_by_phase.values(), default=0.0) * 1000, 3),
        arm_scene_contact_steps=int(mon.arm_contact_steps),
        arm_scene_contact_steps_after_release=int(mon.release_contact_steps),
        max_arm_penetration_mm=round(mon.max_arm_pen * 1000, 3),
        penetration_mm_by_phase={k: round(v * 1000, 3) for k, v in mon.pen_by_phase.items()},
        max_contact_force_n_by_phase={k: round(v, 2) for k, v in mon.force_by_phase.items()}, contacts=mon.contacts,
        released=end.released, held_joints=len(rig.held),
        rest_error_mm=None if rest is None else round(rest[0] * 1000, 3),
        rest_error_deg=None if rest is None else round(rest[1], 3),
        rest_displacement_mm=None if disp is None else round(disp * 1000, 3),
        max_tilt_deg=round(mon.max_tilt, 3) if tilt else None, tilt_limit_deg=task.tilt_limit_deg if tilt else None)


def check_jam(task, cfg: ExecConfig, rig: Rig, mon: Monitor, jam_steps: int) -> tuple[str, int]:
    """(the jam's reason or "", the updated count of consecutive steps over a jam threshold)."""
    held_back = mon.last_force > cfg.jam_contact_n and mon.last_lag > cfg.jam_lag_m
    over = held_back or mon.last_track > cfg.jam_tracking_rad
    jam_steps = jam_steps + 1 if over else 0
    jam = _jam_reason(task, mon, rig, cfg, jam_steps)
    if not jam and mon.arm_touching:
        link, body = mon.last_arm_pair
        jam = (f"the arm's {link} met the {body} {mm_from_goal(task, rig):.0f} mm before the goal, with "
               f"{mon.last_arm_force:.0f} N of contact force: the arm stopped")
    if not jam and mon.last_pen > cfg.jam_penetration_m:
        jam = _pressed_in(task, mon, rig, cfg)
    return jam, jam_steps

