"""What execution takes and gives: :class:`ExecConfig` (physics, control, jam and success thresholds, video),
the :class:`Phase` of a run, and what it measured (:class:`ExecutionMetrics`, :class:`ExecutionReport`).

Why each default is what it is (the measurements behind them) is in ``docs/execution.md``.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np

from pipeline.execution.compliance import ComplianceConfig

__all__ = ["ExecConfig", "Phase", "ExecutionMetrics", "ExecutionReport"]


@dataclass(frozen=True)
class ExecConfig:
    """Physics, control, success thresholds and video settings."""

    physics_hz: float = 240.0  # the control and monitoring rate (Hz)
    physics_substeps: int = 8  # physics substeps per control step (8: 1920 Hz physics)
    position_gain: float = 0.6  # the arm's PyBullet position-control gain
    velocity_gain: float = 1.0  # the arm's PyBullet velocity-control gain
    settle_s: float = 0.5  # held at the goal this long after the trajectory (s)
    release_settle_s: float = 1.5  # tasks that let go: standing by this long after the release (s)
    grasp_max_force_n: float = 2000.0  # the fixed grasp constraint's strength (N)
    goal_tol_m: float = 0.002  # success: the object this near its goal when the settling ends (m)
    goal_tol_deg: float = 2.0  # ... and this near in rotation (deg)
    # after a release, no vertex of the object's convex pieces may end farther than this from where it was let
    # go or from the goal, whichever is nearer (m)
    rest_tol_m: float = 0.005
    max_penetration_m: float = 0.0003  # a run that penetrates the scene deeper than this anywhere fails (m)
    # a jam (docs/execution.md): while the arm moves, the object pressed against the scene (summed normal
    # force over jam_contact_n) and held back from where the commanded arm would put it by more than
    # jam_lag_m, or a joint behind its command by more than jam_tracking_rad, for jam_time_s; or at once, the
    # arm touching the scene, or the object pressed deeper than jam_penetration_m into it
    jam_contact_n: float = 5.0  # summed normal force on the object that counts as pressed (N)
    jam_lag_m: float = 0.002  # the object this far behind where the commanded arm would put it (m)
    jam_time_s: float = 0.05  # ... for this long (s)
    jam_tracking_rad: float = 0.05  # or a joint this far behind its command, as long (rad)
    jam_penetration_m: float = 0.0002  # or at once, the object pressed this deep into the scene (m)
    # while the object is pressed against the scene, the trajectory's clock runs at 1 / (1 + F / this) of real
    # time, F the summed contact force (N)
    contact_slowdown_n: float = 20.0
    jam_backoff_s: float = 0.1  # a jammed arm runs its trajectory backwards this long, then stops (s)
    max_slowdown: float = 4.0  # the clock runs at most this many times slower; the run ends by this x its length
    # the execution world's model error: the reference body moved by this in its own frame, a 4x4 pose as
    # nested tuples, or None (planning keeps the nominal model, as with a real calibration error)
    T_refbody_error: tuple | None = None
    T_grasp_error: tuple | None = None  # the object held off its modelled grasp by this (4x4, object frame)
    # Bullet keeps a contact point until its bodies drift apart by this much (m); set for every run, since it
    # is one global of the library
    contact_breaking_threshold_m: float = 1e-4
    compliance: ComplianceConfig = ComplianceConfig()  # the arm gives way to contact forces in the passage
    # an object that starts this close to the reference body rests on it or sits in its passage: in a world with
    # a model error it starts where the reference body holds it, and the gripper closes on it there (m)
    start_contact_m: float = 0.002
    video: bool = True  # render execution.mp4 and keyframes.png
    video_codec: str | None = None  # None: H.264 where the bundled ffmpeg has it, else mp4v
    fps: float = 30.0  # the video's frame rate (Hz)
    size_wh: tuple = (640, 480)  # the video's size (pixels)
    inset_wh: tuple = (256, 192)  # the close-up inset's size (pixels)
    n_keyframes: int = 6  # frames in keyframes.png


class Phase(StrEnum):
    """What the arm is doing: following the trajectory, holding the object at the goal after it, or
    (tasks that let go) standing by with the gripper open."""

    MOVING = "moving"
    HOLDING = "holding"
    RELEASED = "released"


@dataclass(frozen=True)
class ExecutionMetrics:
    """What execution measured. Lengths in mm, angles in degrees; ``contacts`` maps "a-b" contact pairs to
    their step count, deepest penetration (m), largest normal force (N) and the normal at the deepest."""

    trajectory_s: float
    simulated_s: float
    wall_s: float
    physics_hz: float
    max_tracking_error_rad: float
    goal_error_mm: float
    goal_error_deg: float
    max_penetration_mm: float
    arm_scene_contact_steps: int
    arm_scene_contact_steps_after_release: int
    max_arm_penetration_mm: float
    penetration_mm_by_phase: dict  # phase -> deepest object penetration (mm) while in it
    max_contact_force_n_by_phase: dict  # phase -> largest summed object-scene contact normal force (N)
    contacts: dict
    released: bool
    held_joints: int
    rest_error_mm: float | None = None  # tasks that let go: where the object came to rest
    rest_error_deg: float | None = None
    # after a release, the farthest any point of the object is from where it was let go or from the goal,
    # whichever is nearer
    rest_displacement_mm: float | None = None
    max_tilt_deg: float | None = None  # tasks with a tilt limit (the cup)
    tilt_limit_deg: float | None = None
    jam: str = ""  # why the arm was stopped, with the numbers ("" when it was not)
    compliance_offset_mm: float = 0.0  # the largest offset the compliance gave the object's commanded pose
    compliance_offset_deg: float = 0.0
    goal_on_reference: bool = True  # the goal error is measured where the reference body is (else: the hold)
    max_lag_mm: float = 0.0  # the farthest the object was, in contact, from where the commanded arm held it


@dataclass(frozen=True)
class ExecutionReport:
    success: bool
    reason: str
    metrics: ExecutionMetrics | None = None
    video: Path | None = None
    keyframes: Path | None = None
    n_frames: int = 0
    video_codec: str | None = None  # "h264", or "mp4v" where the bundled ffmpeg has no libx264
    object_times_s: np.ndarray | None = None  # (n,): the executed motion, sampled at the video's rate
    object_poses: np.ndarray | None = None  # (n, 4, 4) T_world_object at those times
    joint_times_s: np.ndarray | None = None  # (m,): every control step of the run
    joint_positions: np.ndarray | None = None  # (m, dof) the arm's measured joint positions (rad) then
    joint_velocities: np.ndarray | None = None  # (m, dof) and velocities (rad/s)

