"""The whole pipeline for one task (the execution issue, section 4): import -> filter -> align -> learn ->
plan -> retime -> execute (with video), every artefact written atomically into one folder, a report with
per-stage timings, and a stage cache for the learned constraints.

The cache key is a hash of the demonstration file's bytes, the body names, the learning settings, the
seed, the package version and the source of the code that learning runs; ``fresh`` ignores it.
"""
from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pybullet as pb

from mocap_io.atomic import atomic_write_bytes, atomic_write_text
from .errors import PipelineError
from .sources import content_hash, import_closure
from .planning.runner import _json_default

__all__ = ["RunConfig", "RunReport", "StageError", "run_task", "cache_dir", "cached_learn", "bench_run_dir"]

log = logging.getLogger(__name__)
VERSION = "0.1.0"


def bench_run_dir(runs: Path, task_name: str, seed: int, retimer: str) -> Path:
    """The folder of one end-to-end benchmark run (``scripts/bench_execution.py``) under ``runs``."""
    return Path(runs) / f"{task_name}-s{seed}-{retimer}"


@dataclass(frozen=True)
class RunConfig:
    seed: int = 0
    method: str = "cbirrt-guiding-pose"
    retimer: str = "toppra"
    video: bool = True
    planning_timeout_s: float = 180.0
    workers: int = 2
    fresh: bool = False
    demo: str | None = None
    moving_body: str | None = None
    reference_body: str | None = None


@dataclass
class RunReport:
    task: str
    out_dir: str
    success: bool = False
    failed_stage: str | None = None
    reason: str = ""
    timings_s: dict = field(default_factory=dict)
    artefacts: dict = field(default_factory=dict)
    planning: dict = field(default_factory=dict)
    retiming: dict = field(default_factory=dict)
    execution: dict = field(default_factory=dict)
    learned_cache: str = ""


class StageError(PipelineError):
    """A stage of the run failed; ``stage`` names it."""

    def __init__(self, stage: str, reason: str):
        super().__init__(f"stage {stage} failed: {reason}")
        self.stage, self.reason = stage, reason


def cache_dir() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "lfd_pr2" / "learned"


#: where learning starts: every project file these import (directly or not) is part of the cache key
_LEARNING_ENTRIES = ("pipeline.learning", "pipeline.demonstration", "tasks")


def _code_hash(root: Path | None = None) -> str:
    """The content of every source file learning can run (the mocap readers, tasks and robots included)
    and of the robot data files: a change to any of them invalidates the cached constraints."""
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    files = import_closure(_LEARNING_ENTRIES, root) + sorted((root / "robots" / "data").glob("*"))
    return content_hash(files, root)


def _cache_key(demo_file: Path, cfg: RunConfig, learn_cfg, task_name: str) -> str:
    h = hashlib.sha256()
    h.update(Path(demo_file).read_bytes())
    h.update(_code_hash().encode())
    h.update(json.dumps({"task": task_name, "moving": cfg.moving_body, "reference": cfg.reference_body,
                         "seed": cfg.seed, "learn": asdict(learn_cfg), "version": VERSION},
                        sort_keys=True, default=str).encode())
    return h.hexdigest()[:20]


def cached_learn(learn_task, demo, demo_file: Path, cfg: RunConfig = RunConfig(), progress=None):
    """The learned constraints of ``learn_task`` from ``demo`` (loaded from ``demo_file``), from the stage
    cache when the demo file, body names, learning settings, seed and version match (``cfg.fresh``
    ignores it), else learned now and cached. Returns (learned, cache file, how-it-was-obtained)."""
    from .learning import LearnConfig, learn, load_learned

    lcfg = LearnConfig()
    lcfg = replace(lcfg, exploration=replace(lcfg.exploration, n_workers=cfg.workers))
    key = _cache_key(demo_file, cfg, lcfg, learn_task.name)
    cached = cache_dir() / key / "learned.json"
    if cached.exists() and not cfg.fresh:
        return load_learned(cached), cached, f"reused the cached constraints ({cached.parent})"
    learned = learn(learn_task, demo, lcfg, np.random.default_rng(cfg.seed), progress=progress)
    learned.save(cached)
    return learned, cached, f"learned in {learned.timings_s['total']:.1f} s"


def _write_json(path: Path, obj) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=1, default=_json_default))


def run_task(task_name: str, out_dir: Path, cfg: RunConfig = RunConfig(), say=print, bar=None) -> RunReport:
    """Run every stage; ``say(line)`` gets one progress line per stage, ``bar(stage, done, total)`` the
    progress of the long ones. Returns the report (also written to ``out_dir/report.json``); a failing
    stage is recorded in it (``failed_stage``, ``reason``) and raised as :class:`StageError`."""
    from tasks import demo_path, get_task

    task = get_task(task_name)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = RunReport(task=task.name, out_dir=str(out))
    stage = "demonstration"
    t_all = time.perf_counter()
    try:
        # 1-3. import, filter, align
        t0 = time.perf_counter()
        from .demonstration import load_demonstration

        demo_file = Path(cfg.demo) if cfg.demo else demo_path(task.name)
        if not demo_file.exists():
            raise StageError(stage, f"{demo_file}: no such file")
        demo = load_demonstration(task, cfg.demo, cfg.moving_body, cfg.reference_body)
        rep.timings_s["demonstration"] = round(time.perf_counter() - t0, 3)
        say(f"[1/5] demonstration: {len(demo)} poses over {demo.times_s[-1] - demo.times_s[0]:.1f} s from "
            f"{demo_file.name} (import, filter, align) in {rep.timings_s['demonstration']:.1f} s")
        # 4. learn (cached)
        stage = "learn"
        t0 = time.perf_counter()
        from .plots import plot_ratio, plot_tsrs

        learn_task = get_task(task.demo_task) if (cfg.demo is None and task.transfer_of) else task
        learned, cached, how = cached_learn(learn_task, demo, demo_file, cfg,
                                            progress=(lambda d, n: bar("learn", d, n)) if bar else None)
        rep.learned_cache = str(cached)
        learned.save(out / "learned.json")
        plot_ratio(learned, out / "ratio.png")
        plot_tsrs(learned, out / "tsr.png")
        rep.artefacts.update(learned=str(out / "learned.json"), ratio_plot=str(out / "ratio.png"), tsr_plot=str(out / "tsr.png"))
        rep.timings_s["learn"] = round(time.perf_counter() - t0, 3)
        n_tsr = sum(t is not None for _, t in learned.guiding)
        say(f"[2/5] learn: {len(learned.segments)} segments, {n_tsr} guiding TSRs; {how}")
        # 5. plan
        stage = "plan"
        t0 = time.perf_counter()
        from tasks import build_scene

        from .planning import CBiRRTConfig, plan, problem_for_task, validate_path

        c = pb.connect(pb.DIRECT)
        try:
            scene = build_scene(task, c, with_robot=True)
            rng = np.random.default_rng(cfg.seed)
            prob = problem_for_task(task, scene, learned, rng)
            res = plan(prob, cfg.method, replace(CBiRRTConfig(), timeout_s=cfg.planning_timeout_s), rng)
            rep.planning = {"method": res.method, "status": res.status, "reason": res.reason, "time_s": round(res.time_s, 3),
                            "stats": res.stats}
            if res.status != "success":
                raise StageError(stage, res.reason)
            buf = io.BytesIO()
            np.savez(buf, path=res.path)
            atomic_write_bytes(out / "path.npz", buf.getvalue())
            rep.artefacts["path"] = str(out / "path.npz")
            rep.timings_s["plan"] = round(time.perf_counter() - t0, 3)
            say(f"[3/5] plan: {res.method} found a validated path of {len(res.path)} waypoints in {res.time_s:.1f} s")
            # 6. retime
            stage = "retime"
            t0 = time.perf_counter()
            from .planning.api import uses_pose_constraint
            from .retiming import RetimeConfig, retime

            cons = tuple(prob.constraints) if uses_pose_constraint(cfg.method) else ()

            def corridor(q):
                idx = np.unique(np.r_[np.arange(0, len(q), 10), len(q) - 1])
                v = validate_path(prob, q[idx], constraints=cons)
                return v.ok, v.reason

            L = scene.robot.limits
            traj = retime(res.path, L.velocity, RetimeConfig(retimer=cfg.retimer), validate=corridor,
                          lower=L.lower, upper=L.upper, continuous=L.continuous)
        finally:
            pb.disconnect(c)
        _write_trajectory(out / "trajectory.csv", traj)
        rep.artefacts["trajectory"] = str(out / "trajectory.csv")
        rep.retiming = {"retimer": traj.retimer, "duration_s": round(traj.duration_s, 3),
                        "limit_ratios": traj.meta.get("limit_ratios"), "attempts": traj.meta.get("attempts")}
        rep.timings_s["retime"] = round(time.perf_counter() - t0, 3)
        say(f"[4/5] retime: {traj.retimer}, {traj.duration_s:.1f} s trajectory, max limit ratios "
            f"v {traj.meta['limit_ratios']['velocity']:.2f} a {traj.meta['limit_ratios']['acceleration']:.2f}")
        # 7. execute (+ video)
        stage = "execute"
        t0 = time.perf_counter()
        from .execution import ExecConfig, execute

        ghost = np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj)[:, :3, 3]
        ex = execute(task, traj, ExecConfig(video=cfg.video), out, ghost_world=ghost,
                     progress=(lambda d, n: bar("execute", d, n)) if bar else None)
        rep.execution = {"success": ex.success, "reason": ex.reason, "metrics": ex.metrics, "n_frames": ex.n_frames}
        if ex.video:
            rep.artefacts["video"] = str(ex.video)
        if ex.keyframes:
            rep.artefacts["keyframes"] = str(ex.keyframes)
        rep.timings_s["execute"] = round(time.perf_counter() - t0, 3)
        m = ex.metrics
        say(f"[5/5] execute: {'success' if ex.success else 'FAILED'}; goal error {m['goal_error_mm']:.2f} mm / "
            f"{m['goal_error_deg']:.2f} deg, max penetration {m['max_penetration_mm']:.2f} mm"
            + (f", rests {m['rest_error_mm']:.2f} mm from the goal after release" if "rest_error_mm" in m else "")
            + (f", max tilt {m['max_tilt_deg']:.1f} deg" if "max_tilt_deg" in m else "")
            + (f"; video {ex.n_frames} frames" if ex.video else ""))
        if not ex.success:
            raise StageError(stage, ex.reason)
        rep.success = True
    except StageError as e:
        rep.failed_stage, rep.reason = e.stage, e.reason
        raise
    except PipelineError as e:
        rep.failed_stage, rep.reason = stage, str(e)
        raise StageError(stage, str(e)) from e
    except Exception as e:  # any other failure (bad input, a bug) is recorded too, then raised as it is
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        rep.failed_stage, rep.reason = stage, f"{type(e).__name__}: {first}".rstrip(": ")
        raise
    finally:
        rep.timings_s["total"] = round(time.perf_counter() - t_all, 3)
        rep.artefacts["report"] = str(out / "report.json")
        _write_json(out / "report.json", asdict(rep))
    return rep


def _write_trajectory(path: Path, traj) -> Path:
    import pandas as pd

    cols = {"time_s": traj.t}
    for i in range(traj.q.shape[1]):
        cols[f"q{i}_rad"] = traj.q[:, i]
    for i in range(traj.q.shape[1]):
        cols[f"qd{i}_rad_s"] = traj.qd[:, i]
    return atomic_write_text(path, pd.DataFrame(cols).to_csv(index=False, float_format="%.6f"))
