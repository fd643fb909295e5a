"""Execution against a world that differs from the planning model: each task is planned and retimed on
the nominal model, then executed with the reference body shifted (in its own frame, along its x, y and z
axes) or turned (about each of its axes), or with the object held off its grasp (along the object's x, y and
z axes). Each row says whether the run succeeded, whether a jam stopped the arm, the deepest penetration,
the largest contact force while moving, the offset the compliance took up and the final errors in the
executed world."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mocap_io.transforms import make_pose, rpy_to_matrix
from tasks import get_task
from pipeline.execution import ExecConfig, execute
from pipeline.benchmarks.planning import learned_in, planned_trajectory

__all__ = ["FaultConfig", "fault_conditions", "fault_rows"]


@dataclass(frozen=True)
class FaultConfig:
    shifts_mm: tuple = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)
    axes: tuple = (0, 1, 2)
    turns_deg: tuple = (0.25, 0.5, 1.0)
    grasp_mm: tuple = (0.5, 1.0)
    seeds: tuple = (0, 1, 2, 3, 4)


def _E(R=None, p=None) -> tuple:
    return tuple(map(tuple, make_pose(R, p)))


def fault_conditions(cfg: FaultConfig) -> list[tuple[str, float, int, tuple | None, tuple | None]]:
    """(kind, size, axis, T_refbody_error, T_grasp_error) for every condition; the errors as nested tuples."""
    out = [("none", 0.0, -1, None, None)] if 0.0 in cfg.shifts_mm else []
    for mm in cfg.shifts_mm:
        for ax in cfg.axes if mm else ():
            out.append(("shift", mm, ax, _E(None, np.eye(3)[ax] * mm / 1000.0), None))
    for deg in cfg.turns_deg:
        for ax in cfg.axes:
            out.append(("turn", deg, ax, _E(rpy_to_matrix(np.eye(3)[ax] * np.radians(deg)), None), None))
    for mm in cfg.grasp_mm:
        for ax in cfg.axes:
            out.append(("grasp", mm, ax, None, _E(None, np.eye(3)[ax] * mm / 1000.0)))
    return out


def fault_rows(task_name: str, seed: int, cfg: FaultConfig, learned_dir: Path, progress=None) -> list[dict]:
    """One row per condition of ``task_name``, planned with ``seed``."""
    task = get_task(task_name)
    traj = planned_trajectory(task, learned_in(task, learned_dir), seed)
    rows = []
    for kind, size, ax, T_ref, T_grasp in fault_conditions(cfg):
        row = {"task": task_name, "seed": seed, "kind": kind, "size": size, "axis": "xyz"[ax] if ax >= 0 else ""}
        if traj is None:
            rows.append({**row, "success": False, "jam": False, "reason": "no plan"})
            continue
        ex = execute(task, traj, ExecConfig(video=False, T_refbody_error=T_ref, T_grasp_error=T_grasp))
        m = ex.metrics
        rows.append({**row, "success": ex.success, "jam": bool(m.jam), "reason": ex.reason[:300],
                     "max_penetration_mm": m.max_penetration_mm,
                     "max_force_moving_n": m.max_contact_force_n_by_phase.get("moving", 0.0),
                     "compliance_offset_mm": m.compliance_offset_mm, "max_lag_mm": m.max_lag_mm,
                     "goal_error_mm": m.goal_error_mm, "goal_error_deg": m.goal_error_deg,
                     "goal_on_reference": m.goal_on_reference, "rest_displacement_mm": m.rest_displacement_mm,
                     "exploded": m.goal_error_mm > 1000.0, "wall_s": m.wall_s})
        if progress:
            progress(rows[-1])
    return rows
