"""The paper's Section 6 suggestion: run the guided planner and a conventional one in parallel and keep
the first valid path. The learned constraints may exclude every solution (a wrong demonstration); the
conventional planner is probabilistically complete, the guided one fast: together, both.

Each entrant runs in its own process (spawn start method: each has its own PyBullet client) on the same
task, the same learned constraints and the same start and goal configurations; its path is validated in
the child. The parent returns the first success, or every entrant's reason when all fail.
"""
from __future__ import annotations

import multiprocessing as mp
import queue
import time

import numpy as np

from .cbirrt import CBiRRTConfig, PlanResult
from .problem import PlanningProblem

__all__ = ["RACE_ENTRANTS", "race"]

RACE_ENTRANTS = ("cbirrt-guiding-pose", "cbirrt")


def _entrant(task_name: str, learned, method: str, cfg: CBiRRTConfig, seed: int, q_start, q_goals,
             out: "mp.Queue") -> None:
    try:
        from tasks import get_task

        from .runner import plan_task

        res, _ = plan_task(get_task(task_name), learned, method, cfg, seed, q_start=q_start, q_goals=q_goals)
        out.put((method, res.status, None if res.path is None else res.path.tolist(), res.time_s, res.reason,
                 res.stats))
    except Exception as e:  # noqa: BLE001 - report any failure of the child to the parent
        out.put((method, "failure", None, 0.0, f"{type(e).__name__}: {e}", {}))


def race(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig = CBiRRTConfig(),
         entrants=RACE_ENTRANTS) -> PlanResult:
    """Run ``entrants`` in parallel processes on the problem's task; first validated path wins. The
    problem must come from :func:`problem_for_task` (``extra["task"]``, ``extra["learned"]``)."""
    from .api import is_applicable

    task_name = problem.extra.get("task")
    learned = problem.extra.get("learned")
    if task_name is None:
        raise ValueError("race needs a task problem (problem_for_task) to start its entrants")
    entrants = [m for m in entrants if is_applicable(problem, m)]
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    out = ctx.Queue()
    seeds = rng.integers(0, 2**31 - 1, len(entrants))
    procs = [ctx.Process(target=_entrant, daemon=True,
                         args=(task_name, learned, m, cfg, int(s),
                               problem.q_start.tolist(), [g.tolist() for g in problem.q_goals], out))
             for m, s in zip(entrants, seeds)]
    for p in procs:
        p.start()
    reasons, winner = {}, None
    deadline = t0 + cfg.timeout_s + 60.0  # children have their own time limit; this is a safety net
    try:
        while len(reasons) < len(procs) and time.perf_counter() < deadline:
            try:
                method, status, path, t, reason, stats = out.get(timeout=0.5)
            except queue.Empty:
                if not any(p.is_alive() for p in procs) and out.empty():
                    break
                continue
            if status == "success":
                winner = (method, np.array(path), t, stats)
                break
            reasons[method] = reason
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
    dt = time.perf_counter() - t0
    if winner is None:
        why = "; ".join(f"{m}: {r}" for m, r in reasons.items()) or "no entrant reported"
        return PlanResult("failure", None, dt, {"entrants": list(entrants)}, f"every entrant failed ({why})")
    method, path, t, stats = winner
    # the winner validated its path under its own chain in its process; the parent re-validates it under
    # the pose constraint where the winner kept it (every entrant keeps it where the task requires it)
    cons = tuple(problem.constraints) if method == "cbirrt-guiding-pose" else ()
    return PlanResult("success", path, dt, {"winner": method, "winner_time_s": t, "entrants": list(entrants),
                                            "winner_stats": stats},
                      edge_constraints=tuple([cons] * (len(path) - 1)))
