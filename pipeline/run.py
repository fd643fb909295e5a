"""The whole pipeline for one task: import -> filter -> align -> learn -> plan -> retime -> execute (with
video), every artefact written atomically into one folder, and a report with per-stage timings. The
learned constraints come from the stage cache (:mod:`pipeline.learning.cache`).
"""
from __future__ import annotations

import logging
import time
from dataclasses import asdict, dataclass, field, replace
from enum import StrEnum
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.core.bullet import pb
from mocap_io.atomic import atomic_write_json, atomic_write_npz, atomic_write_text
from mocap_io.transforms import make_pose, rpy_to_matrix
from tasks import Task, demo_path, resolve_task, with_demo_endpoints
from pipeline.learning.cache import LearnSettings, cached_learn, more_demonstrations
from pipeline.learning.demonstration import load_demonstration
from pipeline.core.errors import PipelineError, StageError
from pipeline.execution import ExecConfig, ExecutionMetrics, execute
from pipeline.outputs.html_report import write_run_page
from pipeline.plan_stage import plan_task
from pipeline.planning import CBiRRTConfig, Method, PlanStatus, object_pose, validate_path
from pipeline.outputs.plots import plot_ratio, plot_tsrs
from pipeline.outputs.recording import write_recording
from pipeline.outputs.ros2_export import export_ros2
from pipeline.execution.retiming import RetimeConfig, Retimer, Trajectory, retime
from pipeline.core.sources import git_commit

__all__ = ["RunStage", "RunConfig", "PlanningSummary", "RetimingSummary", "ExecutionSummary", "RunReport",
           "run_task", "motion_beside_demo", "path_length_m", "kept_on_every_edge"]

log = logging.getLogger(__name__)


class RunStage(StrEnum):
    """The stages of a run, in order; ``RunReport.failed_stage`` names one."""

    DEMONSTRATION = "demonstration"
    LEARN = "learn"
    PLAN = "plan"
    RETIME = "retime"
    EXECUTE = "execute"


@dataclass(frozen=True)
class RunConfig:
    seed: int = 0
    method: Method = Method.CBIRRT_GUIDING_POSE
    retimer: Retimer = Retimer.TOPPRA
    video: bool = True
    planning_timeout_s: float = 180.0
    n_workers: int = 2  # exploration processes (this one and its helpers)
    fresh: bool = False
    demo: str | None = None
    more_demos: tuple = ()  # further mocap files of the same task (with ``demo``), recorded like it
    moving_body: str | None = None
    reference_body: str | None = None
    record: bool = False  # write run.rrd, a 3D recording for the Rerun viewer
    export_ros2: bool = False  # write trajectory.mcap and follow_joint_trajectory_goal.yaml (ROS 2)
    pose_scope: str | None = None  # where the pose constraint holds (pipeline.core.pose_scope); None: the task file's
    # the execution world's model error: the reference body moved by (dx, dy, dz) mm and turned by
    # (roll, pitch, yaw) deg in its own frame; planning keeps the nominal model
    world_error_mm: tuple = (0.0, 0.0, 0.0)
    world_error_deg: tuple = (0.0, 0.0, 0.0)

    def refbody_error(self) -> tuple | None:
        """``T_refbody_error`` for :class:`ExecConfig` (None for a perfect world)."""
        if not any(self.world_error_mm) and not any(self.world_error_deg):
            return None
        T = make_pose(rpy_to_matrix(np.radians(self.world_error_deg)), np.asarray(self.world_error_mm) / 1000.0)
        return tuple(map(tuple, T))

    def learn_settings(self) -> LearnSettings:
        return LearnSettings(seed=self.seed, n_workers=self.n_workers, moving_body=self.moving_body,
                             reference_body=self.reference_body, fresh=self.fresh)


@dataclass(frozen=True)
class PlanningSummary:
    method: str
    status: str
    reason: str
    time_s: float
    stats: dict


@dataclass(frozen=True)
class RetimingSummary:
    retimer: str
    duration_s: float
    limit_ratios: dict | None
    attempts: tuple


@dataclass(frozen=True)
class ExecutionSummary:
    success: bool
    reason: str
    metrics: ExecutionMetrics | None
    n_frames: int
    video_codec: str | None = None


@dataclass
class RunReport:
    """Built stage by stage and written to ``report.json`` whatever happens (as :func:`dataclasses.asdict`)."""

    task: str
    out_dir: str
    task_file: str = ""
    seed: int = 0
    robot: str = "pr2"
    commit: str = ""
    world_error: dict | None = None  # {"mm": (dx, dy, dz), "deg": (r, p, y)} when execution had one
    success: bool = False
    failed_stage: RunStage | None = None
    reason: str = ""
    timings_s: dict = field(default_factory=dict)
    artefacts: dict = field(default_factory=dict)
    planning: PlanningSummary | None = None
    retiming: RetimingSummary | None = None
    execution: ExecutionSummary | None = None
    learned_cache: str = ""
    # the robot's motion beside the demonstration's: durations (s) and the object's path lengths (m)
    motion: dict = field(default_factory=dict)


class _Clock:
    """Which stage is running, and the seconds each took (into ``rep.timings_s``)."""

    def __init__(self, rep: RunReport):
        self.rep, self.stage, self.t0 = rep, RunStage.DEMONSTRATION, time.perf_counter()

    def start(self, stage: RunStage) -> None:
        self.stage, self.t0 = stage, time.perf_counter()

    def stop(self) -> float:
        s = self.rep.timings_s[str(self.stage)] = round(time.perf_counter() - self.t0, 3)
        return s


def _demonstration(task, cfg: RunConfig, clock: _Clock, say):
    demo_file = Path(cfg.demo) if cfg.demo else demo_path(task)
    if not demo_file.exists():
        raise StageError(RunStage.DEMONSTRATION, f"{demo_file}: no such file")
    demo = load_demonstration(task, cfg.demo, cfg.moving_body, cfg.reference_body)
    if cfg.demo:
        more = tuple((load_demonstration(task, f, cfg.moving_body, cfg.reference_body), Path(f))
                     for f in cfg.more_demos)
    else:
        more = more_demonstrations(task)
    s = clock.stop()
    also = f" and {len(more)} more ({', '.join(f.name for _, f in more)})" if more else ""
    say(f"[1/5] demonstration: {len(demo)} poses over {demo.times_s[-1] - demo.times_s[0]:.1f} s from "
        f"{demo_file.name}{also} (import, filter, align) in {s:.1f} s")
    return demo, demo_file, more


def _learn(task, demo, demo_file: Path, more, cfg: RunConfig, out: Path, rep: RunReport, clock: _Clock, say, bar):
    learn_task = task.learn_task if cfg.demo is None else task
    got = cached_learn(learn_task, demo, demo_file, cfg.learn_settings(),
                       progress=(lambda d, n: bar("learn", d, n)) if bar else None, more=more)
    learned = got.constraints
    rep.learned_cache = str(got.file)
    learned.save(out / "learned.json")
    plot_ratio(learned, out / "ratio.png")
    plot_tsrs(learned, out / "tsr.png")
    rep.artefacts.update(learned=str(out / "learned.json"), ratio_plot=str(out / "ratio.png"),
                         tsr_plot=str(out / "tsr.png"))
    clock.stop()
    n_tsr = sum(t is not None for _, t in learned.guiding_ref)
    c = learned.meta.get("demo_contact")
    geo = "" if learned.clearance_m is None or c is None else (
        f"; tightest clearance {learned.clearance_m * 1000:.2f} mm, the demonstration {c['colliding_share']:.0%} "
        f"in contact, at most {c['max_penetration_mm']:.2f} mm deep")
    say(f"[2/5] learn: {len(learned.segments)} segments, {n_tsr} guiding TSRs{geo}; {got.how}")
    return learned


def _plan_and_retime(task, learned, cfg: RunConfig, out: Path, rep: RunReport, clock: _Clock, say):
    """Plan, then retime the path with its validation as the corridor (both on one scene). Returns the
    trajectory and the planned object poses (N, 4, 4)."""
    c = pb.connect(pb.DIRECT)
    try:
        tp = plan_task(task, learned, cfg.method, replace(CBiRRTConfig(), timeout_s=cfg.planning_timeout_s),
                       cfg.seed, client=c, pose_scope=cfg.pose_scope)
        res, prob = tp.result, tp.problem
        rep.planning = PlanningSummary(res.method, res.status, res.reason, round(res.time_s, 3), res.stats)
        if res.status is not PlanStatus.SUCCESS:
            raise StageError(RunStage.PLAN, res.reason)
        atomic_write_npz(out / "path.npz", path=res.path)
        rep.artefacts["path"] = str(out / "path.npz")
        clock.stop()
        say(f"[3/5] plan: {res.method} found a validated path of {len(res.path)} waypoints in {res.time_s:.1f} s"
            + _race_line(res))
        clock.start(RunStage.RETIME)
        cons = kept_on_every_edge(prob.constraints, res.edge_constraints)

        def corridor(q):
            idx = np.unique(np.r_[np.arange(0, len(q), 10), len(q) - 1])
            v = validate_path(prob, q[idx], constraints=cons)
            return v.ok, v.reason

        planned_T = np.array([object_pose(prob, q) for q in res.path])
        L = tp.scene.robot.limits
        traj = retime(res.path, L.velocity, RetimeConfig(retimer=cfg.retimer), validate=corridor,
                      lower=L.lower, upper=L.upper, continuous=L.continuous, accel_limits=L.acceleration)
        planned_traj_T = np.array([object_pose(prob, q) for q in traj.q[::10]])
        spec = tp.scene.robot.spec
    finally:
        pb.disconnect(c)
    _write_trajectory(out / "trajectory.csv", traj, spec.arm_joints, spec.joint_units())
    rep.artefacts["trajectory"] = str(out / "trajectory.csv")
    rep.retiming = RetimingSummary(str(traj.retimer), round(traj.duration_s, 3), traj.limit_ratios, traj.attempts)
    clock.stop()
    say(f"[4/5] retime: {traj.retimer}, {traj.duration_s:.1f} s trajectory, max limit ratios "
        f"v {traj.limit_ratios['velocity']:.2f} a {traj.limit_ratios['acceleration']:.2f}")
    return traj, (planned_T, planned_traj_T)


def kept_on_every_edge(constraints, edge_constraints) -> tuple:
    """The constraints that every edge of a path was planned with (the retimed path's corridor keeps
    them; a path that keeps the pose constraint only in the passage, or a race won without it, has none)."""
    edges = tuple(edge_constraints or ())
    return tuple(c for c in constraints if edges and all(any(x is c for x in e) for e in edges))


def _race_line(res) -> str:
    """The race's outcome: which entrant won, and why each other one did not."""
    if "winner" not in res.stats:
        return ""
    others = "; ".join(f"{m}: {why}" for m, why in res.stats.get("others", {}).items())
    return f" ({res.stats['winner']} won" + (f"; {others}" if others else "") + ")"


def _execute(task, learned, traj: Trajectory, planned, cfg: RunConfig, out: Path, rep: RunReport, clock: _Clock,
             say, bar):
    planned_T, planned_traj_T = planned
    ghost = np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj)[:, :3, 3]
    ex = execute(task, traj, ExecConfig(video=cfg.video, T_refbody_error=cfg.refbody_error()), out, ghost_world=ghost,
                 progress=(lambda d, n: bar("execute", d, n)) if bar else None,
                 render_progress=(lambda d, n: bar("render", d, n)) if bar else None)
    rep.execution = ExecutionSummary(ex.success, ex.reason, ex.metrics, ex.n_frames, ex.video_codec)
    if ex.video:
        rep.artefacts["video"] = str(ex.video)
    if ex.keyframes:
        rep.artefacts["keyframes"] = str(ex.keyframes)
    rep.artefacts["motion"] = str(_write_motion(out / "motion.npz", traj, planned_traj_T, ex))
    if cfg.export_ros2:
        rep.artefacts.update({k: str(v) for k, v in export_ros2(out).items()})
    if cfg.record:
        rep.artefacts["recording"] = str(write_recording(out / "run.rrd", task, learned, planned_T,
                                                         (ex.object_times_s, ex.object_poses)))
    clock.stop()
    m = ex.metrics
    say(f"[5/5] execute: {'success' if ex.success else 'FAILED'}; goal error {m.goal_error_mm:.2f} mm / "
        f"{m.goal_error_deg:.2f} deg, max penetration {m.max_penetration_mm:.2f} mm"
        + (f", rests {m.rest_error_mm:.2f} mm from the goal after release" if m.rest_error_mm is not None else "")
        + (f", max tilt {m.max_tilt_deg:.1f} deg" if m.max_tilt_deg is not None else "")
        + (f"; video {ex.n_frames} frames ({ex.video_codec})" if ex.video else ""))
    if not ex.success:
        raise StageError(RunStage.EXECUTE, ex.reason)


def run_task(task_spec: str | Path | Task, out_dir: Path, cfg: RunConfig = RunConfig(), say=print,
             bar=None) -> RunReport:
    """Run every stage of a task (a built-in name, a task file, or a :class:`~tasks.Task`); ``say(line)`` gets one progress line per stage, ``bar(stage, done, total)`` the
    progress of the long ones. Returns the report (also written to ``out_dir/report.json``). A failing
    stage is recorded in it (``failed_stage``, ``reason``): a :class:`PipelineError` is raised as
    :class:`StageError`, any other exception as it is."""
    task = task_spec if isinstance(task_spec, Task) else resolve_task(task_spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = RunReport(task=task.name, robot=task.robot.name, out_dir=str(out), task_file=str(task.source or ""), seed=cfg.seed, commit=git_commit(),
                    world_error=None if cfg.refbody_error() is None else
                    {"mm": list(cfg.world_error_mm), "deg": list(cfg.world_error_deg)})
    clock = _Clock(rep)
    t_all = time.perf_counter()
    learned = None
    try:
        demo, demo_file, more = _demonstration(task, cfg, clock, say)
        clock.start(RunStage.LEARN)
        learned = _learn(task, demo, demo_file, more, cfg, out, rep, clock, say, bar)
        task = with_demo_endpoints(task, learned.T_ref_obj, demo.T_tool_object)
        clock.start(RunStage.PLAN)
        traj, planned = _plan_and_retime(task, learned, cfg, out, rep, clock, say)
        rep.motion = motion_beside_demo(learned, traj.duration_s, planned[1])
        clock.start(RunStage.EXECUTE)
        _execute(task, learned, traj, planned, cfg, out, rep, clock, say, bar)
        rep.success = True
    except StageError as e:
        rep.failed_stage, rep.reason = RunStage(e.stage), e.reason
        raise
    except PipelineError as e:
        rep.failed_stage, rep.reason = clock.stage, str(e)
        raise StageError(clock.stage, str(e)) from e
    except Exception as e:  # any other failure (bad input, a bug) is recorded too, then raised as it is
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        rep.failed_stage, rep.reason = clock.stage, f"{type(e).__name__}: {first}".rstrip(": ")
        raise
    finally:
        rep.timings_s["total"] = round(time.perf_counter() - t_all, 3)
        rep.artefacts.update(report=str(out / "report.json"), page=str(out / "report.html"))
        atomic_write_json(out / "report.json", asdict(rep))
        _write_page(rep, learned, out)
    return rep


def path_length_m(T: np.ndarray) -> float:
    """The length (m) of the polyline through the translations of poses (N, 4, 4)."""
    P = np.asarray(T)[:, :3, 3]
    return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum()) if len(P) > 1 else 0.0


def motion_beside_demo(learned, trajectory_s: float, T_world_obj_traj: np.ndarray) -> dict:
    """The robot's motion time and the object's path length in task space, beside the demonstration's
    (the poses learning used), and their ratios."""
    t = learned.times_s
    demo_s = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    robot_m, demo_m = path_length_m(T_world_obj_traj), path_length_m(learned.T_ref_obj)
    return {"trajectory_s": round(float(trajectory_s), 3), "demo_duration_s": round(demo_s, 3),
            "duration_ratio": round(trajectory_s / demo_s, 3) if demo_s > 0 else None,
            "object_path_m": round(robot_m, 4), "demo_path_m": round(demo_m, 4),
            "path_ratio": round(robot_m / demo_m, 3) if demo_m > 0 else None}


def _write_page(rep: RunReport, learned, out: Path) -> None:
    """report.html beside report.json; a failure here is logged, never raised over the run's own outcome."""
    try:
        write_run_page(rep, learned, out, rep.robot, rep.seed, rep.commit)
    except Exception as e:  # noqa: BLE001 - the page is a view of report.json, which is already written
        log.warning("%s: report.html not written: %s: %s", out, type(e).__name__, e)


def _write_trajectory(path: Path, traj: Trajectory, names, units) -> Path:
    """``trajectory.csv``: time, then each joint's position, velocity and acceleration, columns named by the
    robot's joint and unit (``r_shoulder_pan_joint_rad``, ``..._rad_s``, ``..._rad_s2``), at full precision
    (every float as it round-trips)."""
    cols = {"time_s": traj.t}
    for suffix, X in (("", traj.q), ("_s", traj.qd), ("_s2", traj.qdd)):
        for i, (n, u) in enumerate(zip(names, units)):
            cols[f"{n}_{u}{suffix}"] = X[:, i]
    return atomic_write_text(path, pd.DataFrame(cols).to_csv(index=False))


def _write_motion(path: Path, traj: Trajectory, planned_T_traj: np.ndarray, ex) -> Path:
    """``motion.npz``: the planned object poses along the trajectory (every 10 ms) and the executed motion
    (the arm's joints at every control step, the object at the video's rate), for the ROS 2 export."""
    return atomic_write_npz(path, planned_times_s=traj.t[::10], planned_T_world_object=planned_T_traj,
                            joint_times_s=ex.joint_times_s, joint_positions=ex.joint_positions,
                            joint_velocities=ex.joint_velocities, object_times_s=ex.object_times_s,
                            T_world_object=ex.object_poses)
