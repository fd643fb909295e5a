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

import dataclasses
import json
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from mocap_io import write_motive
from mocap_io.transforms import (make_pose, pose_from_pq, pq_from_pose, rotvec_to_matrix)
from tasks.catalog import get_task
from tasks.task import Task
from tasks.generators.demo_capture import collision_episodes, mocap_take, tremor_and_drift, wobble
from tasks.generators.demo_script import DemoConfig, SyntheticDemo, generator_clearance_m, noiseless_script_path, passage_exit

__all__ = ["synthesize_demo", "write_demo", "noiseless_path", "DEMO_SEEDS", "SECOND_DEMOS", "second_demo_task",
           "write_second_demo"]

#: the seeds of the committed demonstrations
DEMO_SEEDS = {"unhang_tire": 101, "hang_tire": 102, "remove_nut": 103, "insert_nut": 104, "retrieve_cup": 105}


#: a second demonstration of three paper tasks, each in another style: (file beside demo.csv, seed, what
#: differs). The pose constraint learned from both keeps only the bounds both support
SECOND_DEMOS = {
    "unhang_tire": ("demo_spun.csv", 201, "the wheel turned 75 deg about its axle while it is carried"),
    "hang_tire": ("demo_next_stud.csv", 202, "the wheel hung on the studs turned by one stud (-72 deg)"),
    "retrieve_cup": ("demo_other_side.csv", 205, "the cup carried upright out to the other side of the shelf"),
}


def second_demo_task(task_name: str) -> Task:
    """The paper task as its second demonstration does it (:data:`SECOND_DEMOS`)."""
    task = get_task(task_name)
    if task_name == "unhang_tire":  # the carry ends turned about the wheel's own axle (its z)
        return dataclasses.replace(task, T_ref_goal=task.T_ref_goal @ make_pose(rotvec_to_matrix([0, 0, np.radians(75)])))
    if task_name == "hang_tire":  # the whole motion turned about the hub's axle (the reference z) by a stud
        R = make_pose(rotvec_to_matrix([0, 0, np.radians(-72)]))
        return dataclasses.replace(task, T_ref_start=R @ task.T_ref_start, T_ref_goal=R @ task.T_ref_goal)
    if task_name == "retrieve_cup":  # out to the robot's left instead of its right, upright
        return dataclasses.replace(task, T_ref_goal=make_pose(rotvec_to_matrix([0, 0, 0.9]), [-0.14, 0.13, 0.06]))
    raise ValueError(f"no second demonstration of {task_name!r} (of {', '.join(SECOND_DEMOS)})")


def write_second_demo(task_name: str, out_dir: Path, cfg: DemoConfig = DemoConfig()) -> Path:
    """Synthesise and write the task's second demonstration (Motive 1.23 CSV) into ``out_dir``."""
    name, seed, _ = SECOND_DEMOS[task_name]
    demo = synthesize_demo(task_name, seed, cfg, task=second_demo_task(task_name))
    return write_motive(demo.take, Path(out_dir) / name, version="1.23", units="mm", up="y",
                        capture_start_time="2026-12-02 02.40.11.500 PM")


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
    path, engaged_spans, phase_marks = noiseless_script_path(task, cfg, rng)
    n = len(path)
    t = np.arange(n) * dt
    dp, dr = tremor_and_drift(t, cfg, rng)
    episodes, pushed = collision_episodes(task, path, t, engaged_spans, dp, cfg, rng,
                                           generator_clearance_m(task) if clearance_m is None else clearance_m)
    wobble(task, path, t, dr, cfg, rng)
    rel = np.repeat(np.eye(4)[None], n, axis=0)
    for i in range(n):
        rel[i] = make_pose(rotvec_to_matrix(dr[i]), dp[i])
    T_ref_obj_true = np.einsum("nij,njk->nik", path, rel)
    T_ref_obj_true[:, :3, 3] = path[:, :3, 3] + dp  # translation offsets in the reference frame
    take, T_lab_refbody, gaps = mocap_take(task, task_name, T_ref_obj_true, t, pushed, cfg, rng)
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
