"""Transfer beyond the demonstration (Li & Berenson 2016, Section 6's weakness): the tasks of
``tasks/beyond/`` against the ways out of a spurious pose constraint.

Each task is planned in four configurations: one demonstration under the ``task``, ``passage`` and race
settings, and two demonstrations (the task folder's ``two_demos.toml``) under ``task``. Every seed learns
its own constraints with that seed and plans with it, as ``run_task.py --seed N`` does. A cup's worst
tilt is measured on the path, densely interpolated, of every successful plan.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.core.bullet import pb
from pipeline.core.errors import PipelineError
from pipeline.learning.cache import LearnSettings, learned_for_task
from pipeline.plan_stage import plan_task
from pipeline.planning import CBiRRTConfig, PlanStatus, object_pose
from tasks import build_scene, resolve_task, with_demo_endpoints

__all__ = ["Configuration", "CONFIGURATIONS", "BEYOND_TASKS", "transfer_rows", "transfer_markdown", "worst_tilt_deg"]

ROOT = Path(__file__).resolve().parents[2]
#: the transfer tasks beyond the demonstration, each a folder of tasks/beyond/ with task.toml and two_demos.toml
BEYOND_TASKS = ("hang_tire_next_stud", "unhang_tire_spun", "retrieve_cup_other_side")


@dataclass(frozen=True)
class Configuration:
    """One way to plan a transfer task: its task file in the task's folder, the method and the scope."""

    label: str
    task_file: str
    method: str = "cbirrt-guiding-pose"
    pose_scope: str = "task"


CONFIGURATIONS = (
    Configuration("1 demo, task", "task.toml"),
    Configuration("1 demo, passage", "task.toml", pose_scope="passage"),
    Configuration("1 demo, race", "task.toml", method="race"),
    Configuration("2 demos, task", "two_demos.toml"),
)


def worst_tilt_deg(problem, path: np.ndarray, per_edge: int = 20) -> float:
    """The largest angle (deg) between the object's z axis and the world's along ``path``, each edge
    interpolated in joint space at ``per_edge`` points (as validation checks it)."""
    s = np.linspace(0.0, 1.0, per_edge)[:, None]
    Q = np.concatenate([path[k] + s * (path[k + 1] - path[k]) for k in range(len(path) - 1)])
    return float(max(np.degrees(np.arccos(np.clip(object_pose(problem, q)[2, 2], -1.0, 1.0))) for q in Q))


def _trial(task, learned, conf: Configuration, seed: int, timeout_s: float, scene) -> dict:
    tp = plan_task(task, learned, conf.method, CBiRRTConfig(timeout_s=timeout_s), seed=seed,
                   scene=None if conf.method == "race" else scene, pose_scope=conf.pose_scope)
    res = tp.result
    ok = res.status is PlanStatus.SUCCESS
    tilt = worst_tilt_deg(tp.problem, res.path) if ok and task.tilt_limit_deg is not None else None
    return {"status": str(res.status), "time_s": round(res.time_s, 3), "winner": res.stats.get("winner", ""),
            "worst_tilt_deg": None if tilt is None else round(tilt, 3), "reason": "" if ok else res.reason[:300]}


def transfer_rows(tasks=BEYOND_TASKS, configurations=CONFIGURATIONS, seeds=range(20), timeout_s: float = 60.0,
                  say=lambda s: None) -> list[dict]:
    """One row per (task, configuration, seed)."""
    rows = []
    for name in tasks:
        for conf in configurations:
            task = resolve_task(ROOT / "tasks" / "beyond" / name / conf.task_file)
            c = pb.connect(pb.DIRECT)
            try:
                scene = build_scene(task, c, with_robot=True)
                for s in seeds:
                    learned = learned_for_task(task, settings=LearnSettings(seed=int(s))).constraints
                    try:
                        row = _trial(with_demo_endpoints(task, learned.T_ref_obj), learned, conf, int(s), timeout_s, scene)
                    except PipelineError as e:  # a refusal (a goal outside the constraint) is a row
                        row = {"status": "refused", "time_s": 0.0, "winner": "", "worst_tilt_deg": None,
                               "reason": str(e)[:300]}
                    rows.append({"task": name, "configuration": conf.label, "seed": int(s), **row})
                    say(f"{name} [{conf.label}] seed {s}: {row['status']} {row['time_s']:.2f} s {row['winner']}")
            finally:
                pb.disconnect(c)
    return rows


def _cell(rows: list[dict]) -> tuple[str, str, str]:
    ok = [r for r in rows if r["status"] == "success"]
    med = f"{np.median([r['time_s'] for r in ok]):.2f}" if ok else "-"
    tilts = [r["worst_tilt_deg"] for r in ok if r["worst_tilt_deg"] is not None]
    return f"{len(ok)}/{len(rows)}", med, (f"{max(tilts):.1f}" if tilts else "-")


def transfer_markdown(rows: list[dict], header: str) -> str:
    """The table: per task and configuration, successes, median planning time and the worst cup tilt."""
    lines = [header, "", "| task | configuration | success | median time (s) | worst tilt (deg) | winners / why not |",
             "|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["task"] for r in rows):
        for label in dict.fromkeys(r["configuration"] for r in rows if r["task"] == name):
            sub = [r for r in rows if r["task"] == name and r["configuration"] == label]
            n_ok, med, tilt = _cell(sub)
            wins = sorted({r["winner"] for r in sub if r["winner"]})
            fails = [r["reason"] for r in sub if r["status"] != "success"]
            why = ", ".join(wins) if wins else ""
            if fails:
                why += ("; " if why else "") + f"{len(fails)} failed, e.g. {_short(fails[0])}"
            lines.append(f"| {name} | {label} | {n_ok} | {med} | {tilt} | {why} |")
    return "\n".join(lines) + "\n"


def _short(reason: str) -> str:
    """The first clause of a failure reason, for a table cell."""
    r = reason.replace("|", "/").split(". ")[0].split(": no path can")[0]
    return r[:140]
