"""Run a retimed trajectory on the simulated robot in PyBullet physics (the stand-in for the paper's
Section 5.4 robot runs), monitor it, and record the video.

The world steps at ``physics_hz`` with gravity; the right arm follows the trajectory in position control
with the URDF's effort limits; every other joint is held where it is; the object is held by a fixed
constraint at the grasp with the gripper closed on it (the gripper-object contact pairs are filtered, as
in planning). Tasks that end by letting go (insert nut, hang tire) open the gripper and release the
constraint, then the object must stay where it was put, under gravity. Arm-scene contacts count as a
failure while the arm moves and holds; after the release (the opening fingers may brush the hub) they are
reported separately and the object's rest pose decides.

:func:`execute` runs four steps: setup (scene, grasp, held joints), control (one physics step each),
monitoring (contacts, tracking, tilt, video frames) and the verdict: :mod:`~pipeline.execution.rig`,
:mod:`~pipeline.execution.monitor` and :mod:`~pipeline.execution.verdict`; this module holds the loop.
"""
from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mocap_io.transforms import inv_pose
from pipeline.core.bullet import pb
from pipeline.core.errors import ExecutionError
from pipeline.execution.compliance import Admittance
from pipeline.execution.config import ExecConfig, ExecutionReport, Phase
from pipeline.execution.monitor import Monitor
from pipeline.execution.recorder import ExecutionRecorder
from pipeline.execution.retiming import Trajectory
from pipeline.execution.rig import Rig, control_step, joint_state, object_pose, release, setup_rig, tilt_deg
from pipeline.execution.verdict import RunEnd, check_jam, held_off, metrics, pose_error, verdict

__all__ = ["execute"]

log = logging.getLogger(__name__)


def _n_steps(task, traj: Trajectory, cfg: ExecConfig) -> int:
    """Physics steps of a run: the trajectory, the settling, and the standing-by after a release."""
    t_total = traj.duration_s + cfg.settle_s + (cfg.release_settle_s if task.release_at_goal else 0.0)
    return int(np.ceil(t_total * cfg.physics_hz))


@dataclass
class _Loop:
    """The control loop's state: the phase, the trajectory's own clock ``tau``, the goal error once measured,
    the jam (its reason, the steps over a threshold, when the run stops, the clock backing off from
    ``tau_jam``, or None: the arm stays at ``q_jam``), and where the object was let go."""

    phase: Phase = Phase.MOVING
    tau: float = 0.0
    goal_err: tuple | None = None
    jam: str = ""
    jam_steps: int = 0
    stop_at: float | None = None
    t_end: float | None = None  # when the trajectory ended
    tau_back: float | None = None
    tau_jam: float = 0.0
    q_jam: np.ndarray | None = None
    T_put: np.ndarray | None = None
    q_cmd: np.ndarray | None = None  # the last commanded configuration, compliance included


def _jammed_command(s: _Loop, traj: Trajectory, cfg: ExecConfig, rig: Rig, adm: Admittance, hold, dt: float):
    """After a jam: the arm backs off along its trajectory, then holds there."""
    if s.tau_back is None:
        return s.q_jam, hold
    s.tau_back = max(s.tau_back - dt, s.tau_jam - cfg.jam_backoff_s, 0.0)
    q_cmd, qd_cmd = traj.at(s.tau_back)
    return _comply(rig, adm, q_cmd, hold, None, dt, False), -qd_cmd


def _settle_or_release(task, traj: Trajectory, s: _Loop, cfg: ExecConfig, rig: Rig, mon: Monitor, adm: Admittance,
                       hold, t: float, dt: float) -> bool:
    """After the trajectory: hold the object at the goal for ``settle_s``, measure the goal error, then (tasks
    that let go) release it and stand by for ``release_settle_s``. Returns whether the run ends here."""
    s.t_end = t if s.t_end is None else s.t_end
    if s.phase is Phase.MOVING:  # the trajectory is done: hold the object at the goal
        s.phase = Phase.HOLDING
    if s.phase is Phase.HOLDING and t >= s.t_end + cfg.settle_s:
        q_end = _comply(rig, adm, traj.q[-1], hold, None, dt, False)
        s.goal_err = pose_error(object_pose(rig), _goal(task, rig, q_end))
        s.jam = held_off(task, cfg, mon, s.goal_err)
        if s.jam:  # not at its goal and held there by the scene: a jam, and no release
            log.warning("%s: %s", task.name, s.jam)
            return True
        if not task.release_at_goal:
            return True
        s.T_put = object_pose(rig)  # where it is let go
        release(task, rig)
        s.phase = Phase.RELEASED
    elif s.phase is Phase.RELEASED and t >= s.t_end + cfg.settle_s + cfg.release_settle_s:
        return True
    return False


def _command(task, traj: Trajectory, cfg: ExecConfig, rig: Rig, mon: Monitor, adm: Admittance, s: _Loop, t: float,
             moving: bool, hold, dt: float):
    """The arm's command (q, qd) at time ``t``, or None when the run ends here."""
    if s.jam:  # back off, then hold there, for settle_s in all, then end
        q_cmd, qd_cmd = _jammed_command(s, traj, cfg, rig, adm, hold, dt)
        return None if t >= s.stop_at else (q_cmd, qd_cmd)
    if moving:
        rate = max(1.0 / cfg.max_slowdown, 1.0 / (1.0 + mon.last_force / cfg.contact_slowdown_n))
        q_cmd, qd_cmd = traj.at(s.tau)
        s.tau += dt * rate
        return q_cmd, qd_cmd * rate
    if _settle_or_release(task, traj, s, cfg, rig, mon, adm, hold, t, dt):
        return None
    return traj.q[-1], hold


def _watch_jam(task, s: _Loop, cfg: ExecConfig, rig: Rig, mon: Monitor, moving: bool, t: float) -> None:
    """After a physics step: has the arm jammed? Then it backs off along the trajectory (so that it stops
    without pressing on), and the run stops ``settle_s`` later."""
    if s.phase is Phase.RELEASED or s.jam:
        return
    s.jam, s.jam_steps = check_jam(task, cfg, rig, mon, s.jam_steps)
    if s.jam:
        log.warning("%s: %s", task.name, s.jam)
        s.tau_jam, s.tau_back, s.q_jam = s.tau, (s.tau if moving else None), s.q_cmd
        s.stop_at = t + cfg.settle_s


def _run(task, traj: Trajectory, cfg: ExecConfig, rig: Rig, rec: ExecutionRecorder | None, progress,
         track: list, joints: list):
    """The control loop: the trajectory, then ``settle_s`` holding at its end, then (tasks that let go)
    the release and ``release_settle_s`` standing by. The goal error is measured when the settling ends.
    The trajectory runs on its own clock ``tau``, which slows down while the object is pressed against the
    scene (``ExecConfig.contact_slowdown_n``), so that the compliance has time to give way.
    ``track`` receives (time, T_world_object) at the video's frame rate, ``joints`` (time, q, qd) at every
    control step. Returns the metrics."""
    dt, n_est = 1.0 / cfg.physics_hz, _n_steps(task, traj, cfg)
    mon = Monitor(task, rig, max_tilt=tilt_deg(rig.T_obj0))
    hold = np.zeros(len(rig.scene.robot.arm_joints))
    every = max(1, int(round(cfg.physics_hz / cfg.fps)))
    adm, s = Admittance(cfg.compliance), _Loop()
    t_wall = time.perf_counter()
    k = 0
    for k in range(int(cfg.max_slowdown * n_est) + 1):
        t = k * dt
        moving = not s.jam and s.tau <= traj.duration_s
        cmd = _command(task, traj, cfg, rig, mon, adm, s, t, moving, hold, dt)
        if cmd is None:
            break
        q_cmd, qd_cmd = cmd
        if not s.jam:
            q_cmd = _comply(rig, adm, q_cmd, qd_cmd, mon.last_wrench, dt, update=moving)
        s.q_cmd = q_cmd
        control_step(rig, cfg, q_cmd, qd_cmd)
        mon.step(s.phase, q_cmd, moving)
        joints.append((t, *joint_state(rig)))
        _watch_jam(task, s, cfg, rig, mon, moving, t)
        if k % every == 0:
            track.append((t, object_pose(rig)))
        if rec is not None:
            rec.step(rig.scene, k, t, s.phase)
        if progress is not None and k % 60 == 0:
            progress(min(k + 1, n_est), n_est)
    if s.goal_err is None and not s.jam:  # the run hit its step limit: judge where the object is
        s.goal_err = pose_error(object_pose(rig), _goal(task, rig, s.q_cmd))
    end = RunEnd(s.goal_err, object_pose(rig), s.T_put, traj.duration_s, k + 1, time.perf_counter() - t_wall,
                 s.phase is Phase.RELEASED)
    m = metrics(task, cfg, rig, mon, end)
    return dataclasses.replace(m, jam=s.jam, goal_on_reference=rig.goal_on_reference,
                               max_lag_mm=round(mon.max_lag * 1000, 3),
                               compliance_offset_mm=round(adm.max_offset_m * 1000, 3),
                               compliance_offset_deg=round(float(np.degrees(adm.max_offset_rad)), 3))


def _goal(task, rig: Rig, q_cmd: np.ndarray) -> np.ndarray:
    """Where the object must be when the settling ends. A goal on the reference body is where that body
    really is (the executed world). A goal in free space is where the arm, at its commanded end, holds the
    object by the grasp it closed: a grasp off its model (or a reference-body error carried in the grasp
    of an object that started on it) moves the object there and is no failure of the task."""
    return task.T_world_goal if rig.goal_on_reference else rig.model.fk(q_cmd) @ rig.T_tool_obj


def _comply(rig: Rig, adm: Admittance, q_cmd, qd_cmd, wrench, dt: float, update: bool) -> np.ndarray:
    """The commanded arm configuration with the compliance's offset; ``update`` (while the trajectory runs)
    first feeds the last contact wrench to the admittance."""
    if not adm.cfg.enabled:
        return q_cmd
    J, _ = rig.model.jacobian(q_cmd, rig.T_tool_obj[:3, 3])
    if update:
        adm.update(wrench[0], wrench[1], J[:3] @ qd_cmd, dt)
    return q_cmd + adm.joint_offset(J) if adm.active else q_cmd


def execute(task, traj: Trajectory, cfg: ExecConfig = ExecConfig(), out_dir: Path | None = None,
            ghost_world: np.ndarray | None = None, progress=None, render_progress=None) -> ExecutionReport:
    """Execute ``traj`` for ``task`` in a new DIRECT physics client; video and keyframes into ``out_dir``
    when ``cfg.video``. ``ghost_world`` (n, 3): the demonstrated object path, drawn in the video.
    ``progress(step, n_steps)`` is called every 60 physics steps, ``render_progress(frame, n_frames)`` while
    the video's frames are rendered (after the physics, :mod:`pipeline.execution.recorder`). With ``cfg.T_refbody_error`` the
    reference body stands off its modelled pose, and the goal and rest errors are measured against where
    the goal is in that world."""
    T_world_error = np.eye(4)
    if cfg.T_refbody_error is not None:  # the world differs from the planning model
        T_wr = task.T_world_refbody @ np.array(cfg.T_refbody_error)
        T_world_error = T_wr @ inv_pose(task.T_world_refbody)
        task = dataclasses.replace(task, T_world_refbody=T_wr)
    c = pb.connect(pb.DIRECT)
    rec = None
    try:
        rig = setup_rig(task, traj, cfg, c, T_world_error)
        if cfg.video and out_dir is not None:
            rec = ExecutionRecorder(task, cfg, out_dir, ghost_world)
        track: list = []
        joints: list = []
        m = _run(task, traj, cfg, rig, rec, progress, track, joints)
        video, keys = (None, None) if rec is None else rec.finish(rig.scene, render_progress)
        n_frames = 0 if rec is None else rec.n_frames
        codec = None if rec is None else rec.codec
        fails = verdict(task, cfg, m)
        return ExecutionReport(not fails, "; ".join(fails), m, video, keys, n_frames, codec,
                               np.array([t for t, _ in track]), np.array([T for _, T in track]),
                               np.array([j[0] for j in joints]), np.array([j[1] for j in joints]),
                               np.array([j[2] for j in joints]))
    except pb.error as e:
        raise ExecutionError(f"{task.name}: PyBullet failed during execution: {e}") from e
    finally:
        if rec is not None:
            rec.close()
        pb.disconnect(c)
