"""Planning benchmark: tasks x methods x seeds, each trial one :func:`~pipeline.plan_stage.plan_task`
in a worker process, rows appended to a CSV as trials finish (resumable: finished (task, method, seed)
rows are skipped), summary per task and method, and the breakdown of planning time."""
from __future__ import annotations

import csv
import hashlib
import io
import multiprocessing as mp
import platform
from dataclasses import replace
from pathlib import Path

import time

import numpy as np

from pipeline.bullet import pb
from mocap_io.atomic import atomic_write_text
from tasks import build_scene, get_task
from ..learning import load_learned
from ..plan_stage import plan_task
from ..planning import CBiRRTConfig

__all__ = ["run_trials", "trial_row", "check_cost_us", "summarize", "breakdown", "markdown", "machine_label", "FIELDS"]

FIELDS = ["task", "method", "seed", "status", "reason", "time_s", "n_waypoints", "validation_checks",
          "collision_checks", "check_time_s", "clearance_time_s", "projection_time_s", "ik_time_s",
          "check_cost_us", "path_sha", "machine"]


_CACHE: dict = {}  # per worker process: task name -> (client, scene), kept between trials


def _trial(args):
    task_name, method, seed, timeout_s, learned_path = args
    learned = load_learned(learned_path) if learned_path else None
    return trial_row(task_name, method, seed, timeout_s, learned)


def trial_row(task_name: str, method: str, seed: int, timeout_s: float, learned) -> dict:
    """One planning trial (:func:`plan_task` on this process's cached scene of the task) as a result row,
    with the raw cost of one collision check measured on the same problem."""
    task = get_task(task_name)
    if task_name not in _CACHE:
        c = pb.connect(pb.DIRECT)
        _CACHE[task_name] = (c, build_scene(task, c, with_robot=True))
    _, scene = _CACHE[task_name]
    tp = plan_task(task, learned, method, replace(CBiRRTConfig(), timeout_s=timeout_s), seed=seed, scene=scene)
    res = tp.result
    c, t = res.stats.get("counts", {}), res.stats.get("times_s", {})
    return {"task": task_name, "method": method, "seed": seed, "status": res.status, "reason": res.reason,
            "time_s": round(res.time_s, 3), "n_waypoints": 0 if res.path is None else len(res.path),
            "validation_checks": res.stats.get("validation", {}).get("n_checks", 0),
            "collision_checks": c.get("collision_check", 0), "check_time_s": t.get("collision_check", 0.0),
            "clearance_time_s": t.get("clearance_query", 0.0), "projection_time_s": t.get("projection", 0.0),
            "ik_time_s": t.get("ik", 0.0), "check_cost_us": check_cost_us(tp.problem),
            "path_sha": _path_sha(res.path), "machine": machine_label()}


def _path_sha(path) -> str:
    """The first 16 hex digits of the SHA-256 of the path's float64 bytes ("" without a path): two runs
    found the same path exactly when these agree."""
    if path is None:
        return ""
    return hashlib.sha256(np.ascontiguousarray(path, dtype=np.float64).tobytes()).hexdigest()[:16]


def check_cost_us(prob, n: int = 200) -> float:
    """The raw cost of one collision check at the start configuration (the breakdown's baseline)."""
    t0 = time.perf_counter()
    for _ in range(n):
        prob.checker.in_collision(prob.q_start)
    return round((time.perf_counter() - t0) / n * 1e6, 1)


def machine_label() -> str:
    return f"{platform.node()} {platform.processor() or platform.machine()} {mp.cpu_count()} cores"


def _read(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _write(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=FIELDS)
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def run_trials(tasks, methods, seeds, timeout_s: float, learned_dir: Path, out_csv: Path, workers: int = 2,
               progress=None) -> list[dict]:
    """Run the missing trials; ``learned_dir/<demo task>/learned.json`` must exist (see scripts)."""
    rows = _read(out_csv)
    done = {(r["task"], r["method"], int(r["seed"])) for r in rows}
    todo = []
    for t in tasks:
        task = get_task(t)
        lp = Path(learned_dir) / (task.demo_task if task.transfer_of else t) / "learned.json"
        for m in methods:
            for s in seeds:
                if (t, m, s) not in done:
                    todo.append((t, m, s, timeout_s, str(lp)))
    ctx = mp.get_context("spawn")
    with ctx.Pool(workers) as pool:
        for k, row in enumerate(pool.imap_unordered(_trial, todo)):
            rows.append(row)
            _write(out_csv, rows)
            if progress:
                progress(k + 1, len(todo), row)
    return rows


def summarize(rows: list[dict]) -> dict:
    out = {}
    for r in rows:
        key = f"{r['task']}|{r['method']}"
        d = out.setdefault(key, {"n": 0, "success": 0, "not_applicable": 0, "times": []})
        d["n"] += 1
        if r["status"] == "success":
            d["success"] += 1
            d["times"].append(float(r["time_s"]))
        elif r["status"] == "not_applicable":
            d["not_applicable"] += 1
    for d in out.values():
        ts = np.array(d.pop("times"))
        d.update(median_s=float(np.median(ts)) if len(ts) else None, mean_s=float(ts.mean()) if len(ts) else None,
                 std_s=float(ts.std()) if len(ts) else None, max_s=float(ts.max()) if len(ts) else None)
    return out


def breakdown(rows: list[dict]) -> dict:
    """Per task: median planning time and the share of it spent in collision checks and clearance queries,
    with the raw cost of one check measured in the same trials."""
    out = {}
    for r in rows:
        if r["status"] != "success":
            continue
        d = out.setdefault(r["task"], {"t": [], "check": [], "clear": [], "proj": [], "ik": [], "n": [], "cost": []})
        d["t"].append(float(r["time_s"]))
        d["check"].append(float(r["check_time_s"]))
        d["clear"].append(float(r["clearance_time_s"]))
        d["proj"].append(float(r["projection_time_s"]))
        d["ik"].append(float(r["ik_time_s"]))
        d["n"].append(float(r["collision_checks"]))
        d["cost"].append(float(r["check_cost_us"]))
    res = {}
    for t, d in out.items():
        T = np.sum(d["t"])
        res[t] = {"median_s": float(np.median(d["t"])), "checks_share": float(np.sum(d["check"]) / T),
                  "clearance_share": float(np.sum(d["clear"]) / T), "projection_share": float(np.sum(d["proj"]) / T),
                  "ik_share": float(np.sum(d["ik"]) / T), "median_checks": float(np.median(d["n"])),
                  "raw_check_us": float(np.median(d["cost"])),
                  "check_us_in_planner": float(1e6 * np.sum(d["check"]) / max(np.sum(d["n"]), 1))}
    return res


def markdown(rows: list[dict]) -> str:
    """Success and time per task and method, with the planning-time breakdown."""
    s = summarize(rows)
    tasks = list(dict.fromkeys(r["task"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    lines = ["| task | " + " | ".join(methods) + " |", "|---|" + "---|" * len(methods)]
    for t in tasks:
        cells = []
        for m in methods:
            d = s.get(f"{t}|{m}")
            if d is None:
                cells.append("")
            elif d["not_applicable"]:
                cells.append("N/A")
            else:
                med = "" if d["median_s"] is None else f", median {d['median_s']:.1f} s, mean {d['mean_s']:.1f} +- {d['std_s']:.1f} s"
                cells.append(f"{d['success']}/{d['n']}{med}")
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    b = breakdown(rows)
    lines += ["", "| task | median s | checks | clearance queries | projection | IK | median checks | raw check us | check us in planner |",
              "|---|---|---|---|---|---|---|---|---|"]
    for t, d in b.items():
        lines.append(f"| {t} | {d['median_s']:.2f} | {d['checks_share']:.0%} | {d['clearance_share']:.0%} | "
                     f"{d['projection_share']:.0%} | {d['ik_share']:.0%} | {d['median_checks']:.0f} | {d['raw_check_us']:.0f} | "
                     f"{d['check_us_in_planner']:.0f} |")
    return "\n".join(lines) + "\n"
