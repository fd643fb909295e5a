"""Execution against a world that differs from the planning model: each task is planned and retimed on
the nominal model, then executed with the reference body shifted (in its own frame, along its x, y and z
axes) or turned (about its x axis), or with the object held off its grasp (along the object's x axis).
Each row says whether the run succeeded, whether a jam stopped the arm, the deepest penetration, the
largest contact force while moving and the final errors in the executed world."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mocap_io.transforms import make_pose, rpy_to_matrix
from tasks import get_task
from ..execution import ExecConfig, execute
from .planning import learned_in, planned_trajectory

__all__ = ["FaultConfig", "fault_conditions", "fault_rows"]


@dataclass(frozen=True)
class FaultConfig:
    shifts_mm: tuple = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0)
    axes: tuple = (0, 1, 2)
    turns_deg: tuple = (0.25, 0.5, 1.0)
    grasp_mm: tuple = (0.5, 1.0)
    seeds: tuple = (0, 1, 2, 3, 4)


def fault_conditions(cfg: FaultConfig) -> list[tuple[str, float, int, np.ndarray | None, np.ndarray | None]]:
    """(kind, size, axis, T_refbody_error, T_grasp_error) for every condition."""
    out = [("none", 0.0, -1, None, None)] if 0.0 in cfg.shifts_mm else []
    for mm in cfg.shifts_mm:
        if mm == 0.0:
            continue
        for ax in cfg.axes:
            d = np.zeros(3)
            d[ax] = mm / 1000.0
            out.append(("shift", mm, ax, make_pose(None, d), None))
    for deg in cfg.turns_deg:
        out.append(("turn", deg, 0, make_pose(rpy_to_matrix(np.radians([deg, 0.0, 0.0])), None), None))
    for mm in cfg.grasp_mm:
        out.append(("grasp", mm, 0, None, make_pose(None, [mm / 1000.0, 0.0, 0.0])))
    return out


def fault_rows(task_name: str, cfg: FaultConfig, learned_dir: Path, progress=None) -> list[dict]:
    """One row per (seed, condition) of ``task_name``."""
    task = get_task(task_name)
    learned = learned_in(task, learned_dir)
    conds = fault_conditions(cfg)
    rows = []
    for seed in cfg.seeds:
        traj = planned_trajectory(task, learned, seed)
        for kind, size, ax, T_ref, T_grasp in conds:
            row = {"task": task_name, "seed": seed, "kind": kind, "size": size, "axis": "xyz"[ax] if ax >= 0 else ""}
            if traj is None:
                rows.append({**row, "success": False, "jam": False, "reason": "no plan"})
                continue
            ecfg = ExecConfig(video=False, T_refbody_error=None if T_ref is None else tuple(map(tuple, T_ref)),
                              T_grasp_error=None if T_grasp is None else tuple(map(tuple, T_grasp)))
            ex = execute(task, traj, ecfg)
            m = ex.metrics
            rows.append({**row, "success": ex.success, "jam": bool(m.jam), "reason": ex.reason[:200],
                         "max_penetration_mm": m.max_penetration_mm,
                         "max_force_moving_n": m.max_contact_force_n_by_phase.get("moving", 0.0),
                         "goal_error_mm": m.goal_error_mm, "goal_error_deg": m.goal_error_deg,
                         "rest_error_mm": m.rest_error_mm, "exploded": m.goal_error_mm > 1000.0})
            if progress:
                progress(rows[-1])
    return rows
