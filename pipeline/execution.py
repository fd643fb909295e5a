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
monitoring (contacts, tracking, tilt, video frames) and the verdict.
"""
from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from pipeline.bullet import pb
from mocap_io.transforms import inv_pose, pose_from_pq, pq_from_pose, rotation_angle
from tasks import build_scene
from .compliance import Admittance, ComplianceConfig
from .errors import ExecutionError
from .retiming import Trajectory
from .execution_video import ExecutionRecorder

__all__ = ["ExecConfig", "Phase", "ExecutionMetrics", "ExecutionReport", "execute"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExecConfig:
    """Physics, control, success thresholds and video settings."""

    physics_hz: float = 240.0  # the control and monitoring rate
    # physics substeps per control step (1920 Hz physics): resting contact sinks 0.07 mm into the stud
    # instead of 1.23 mm at 240 Hz (insert_nut released on its stud); 4 gave 0.28 mm, 6 gave 0.19 mm
    physics_substeps: int = 8
    # the arm follows the trajectory in position control with these PyBullet motor gains
    position_gain: float = 0.6
    velocity_gain: float = 1.0
    # held at the goal this long after the trajectory, then (tasks that let go) standing by after the release
    settle_s: float = 0.5
    release_settle_s: float = 1.5
    grasp_max_force_n: float = 2000.0  # the fixed grasp constraint's strength
    # success: the object within these of the goal when the settling ends, and at rest after a release
    goal_tol_m: float = 0.002
    goal_tol_deg: float = 2.0
    # after a release no point of the object (the vertices of its convex pieces) may end farther than this
    # from where it was let go (at the goal, within goal_tol) or from the goal, whichever is nearer: a nut
    # sagging onto its stud by its clearance and spinning a few degrees about it moves its corners by
    # ~2 mm, a wheel turned 3 degrees on its hub moves its rim by 16 mm; a wheel let go 1 degree off a
    # turned hub settles onto it
    rest_tol_m: float = 0.005
    max_penetration_m: float = 0.0003  # anywhere, in any phase: a deeper run is never a success
    # jam: while the arm moves, the object in contact with the scene (summed normal force over
    # jam_contact_n) and held back from where the commanded arm would put it by more than jam_lag_m, or a
    # joint behind its command by more than jam_tracking_rad, for jam_time_s, or at once the arm itself
    # touching the scene (a run whose arm touches the scene fails in any case, so it stops there); the arm
    # then backs off and the run fails. A brushing contact presses hard but does not hold the object back:
    # nominal runs of the eight tasks (seed 0) reach 71 N (remove_nut) with the object within 0.1 mm of its
    # commanded pose and 0.003 rad of tracking error
    jam_contact_n: float = 5.0  # summed normal force on the object that counts as pressed
    jam_lag_m: float = 0.002  # the object this far behind where the commanded arm would put it
    jam_time_s: float = 0.05  # ... for this long
    jam_tracking_rad: float = 0.05  # or a joint this far behind its command, as long
    # ... or at once, the object pressed deeper than this into the scene while the arm moves (successful runs
    # of the fault benchmark stay within 0.15 mm; a run past max_penetration_m fails in any case)
    jam_penetration_m: float = 0.0002
    # while the object is pressed against the scene the trajectory's clock runs at 1 / (1 + F / this) of
    # real time (F the summed contact force, N), at most max_slowdown times slower: the arm slows down in
    # contact and the compliance has time to give way; the run ends by max_slowdown times its nominal length
    contact_slowdown_n: float = 20.0
    # a jammed arm runs its trajectory backwards, at the trajectory's own speed, for this long, then stops
    # there (a jump back in one step bounces the object into the other side of the passage)
    jam_backoff_s: float = 0.1
    max_slowdown: float = 4.0
    # the execution world's model error: the reference body moved by this in its own frame (planning
    # keeps the nominal model, as with a real calibration error)
    T_refbody_error: tuple | None = None  # a 4x4 pose as nested tuples, or None
    # the object held off its modelled grasp by this (a 4x4 pose in the object's frame, or None)
    T_grasp_error: tuple | None = None
    # Bullet keeps a contact point until its bodies drift apart by this much (m); every measured run
    # (run_task, the end-to-end and fault benchmarks) planned first in its process and so ran at
    # planning's 0.1 mm
    contact_breaking_threshold_m: float = 1e-4
    # the arm gives way to contact forces in the passage (pipeline.compliance)
    compliance: ComplianceConfig = ComplianceConfig()
    # an object that starts this close to the reference body rests on it or sits in its passage: in a world
    # with a model error it starts where the reference body holds it, and the gripper closes on it there
    start_contact_m: float = 0.002
    video: bool = True
    video_codec: str | None = None  # None: H.264 where the bundled ffmpeg has it, else mp4v
    fps: float = 30.0
    size_wh: tuple = (640, 480)
    inset_wh: tuple = (256, 192)
    n_keyframes: int = 6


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


@dataclass
class _Rig:
    """The scene set up for execution: the robot, the held object, the grasp constraint, and the forces
    that counterbalance the arm links' weight."""

    scene: object
    cid: int
    held: list
    comp: list
    arm_links: set
    env: set
    T_obj0: np.ndarray
    T_tool_obj: np.ndarray  # the grasp as executed (the model's, or off it by T_grasp_error)
    model: object = None  # the arm's world-frame kinematics (robots.robot.ArmModel)
    # the goal is on the reference body (a nut on its stud), not in free space (the nut pulled off it)
    goal_on_reference: bool = True


def _hold_other_joints(robot, arm: set) -> list:
    c, b = robot.client, robot.body
    idx = [j for j in range(pb.getNumJoints(b, physicsClientId=c))
           if pb.getJointInfo(b, j, physicsClientId=c)[2] != pb.JOINT_FIXED and j not in arm]
    if not idx:  # an arm alone (the Kinova: its fingers are fixed in the URDF)
        return []
    cur = [s[0] for s in pb.getJointStates(b, idx, physicsClientId=c)]
    # held, not driven: the torso lift carries the whole upper body (its URDF effort would let it sink)
    pb.setJointMotorControlArray(b, idx, pb.POSITION_CONTROL, targetPositions=cur, forces=[1e4] * len(idx),
                                 physicsClientId=c)
    return idx


def _tilt_deg(T: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))


def _object_pose(rig: _Rig) -> np.ndarray:
    c = rig.scene.robot.client
    return pose_from_pq(*pb.getBasePositionAndOrientation(rig.scene.moving, physicsClientId=c))


def _touches_reference(scene, T_world_obj: np.ndarray, within_m: float) -> bool:
    """Whether the object at ``T_world_obj`` comes within ``within_m`` of the reference body (moves it)."""
    scene.set_object_pose(T_world_obj)
    return bool(pb.getClosestPoints(scene.moving, scene.reference, within_m, physicsClientId=scene.robot.client))


def _start_pose(scene, cfg: ExecConfig, T_nominal: np.ndarray, T_world_error: np.ndarray) -> np.ndarray:
    """Where the object starts: at the arm's grasp (``T_nominal``), or, when it starts within
    ``start_contact_m`` of the reference body (resting on it, or in its passage), moved with the reference
    body's model error ``T_world_error`` (world frame): the gripper then closes on it where it is."""
    if np.allclose(T_world_error, np.eye(4)) or not _touches_reference(scene, T_nominal, cfg.start_contact_m):
        return T_nominal
    log.info("the %s starts on the %s: it starts moved with the %s's model error", scene.task.moving.name,
             scene.task.reference.name, scene.task.reference.name)
    return T_world_error @ T_nominal


def _setup(task, traj: Trajectory, cfg: ExecConfig, c: int, T_world_error: np.ndarray) -> _Rig:
    """The scene in client ``c`` with gravity, the arm at the trajectory's start, the object held by a
    fixed constraint at the grasp, every other joint held, and the arm's weight counterbalanced.
    ``T_world_error``: the reference body's model error in the world frame (see :func:`_start_pose`)."""
    # Bullet's contact breaking threshold is one global of the library, not a setting of a client: left
    # alone, execution would inherit whatever the last scene built in this process set (planning's
    # 0.1 mm, or Bullet's 2 cm in a fresh process), and the same run would give other contacts. Set it.
    scene = build_scene(task, c, with_robot=True, for_rendering=cfg.video,
                        contact_breaking_threshold_m=cfg.contact_breaking_threshold_m, freeze_held=True)
    scene.checker.for_physics()
    robot, moving = scene.robot, scene.moving
    pb.setGravity(0, 0, -9.81, physicsClientId=c)
    pb.setTimeStep(1.0 / cfg.physics_hz, physicsClientId=c)
    pb.setPhysicsEngineParameter(numSubSteps=int(cfg.physics_substeps), physicsClientId=c)
    q0 = traj.q[0]
    robot.set_arm(q0)
    T_tool_obj = task.T_tool_object if cfg.T_grasp_error is None else task.T_tool_object @ np.array(cfg.T_grasp_error)
    goal_on_reference = _touches_reference(scene, task.T_world_goal, cfg.start_contact_m)
    T_obj0 = _start_pose(scene, cfg, robot.fk(q0) @ T_tool_obj, T_world_error)
    T_tool_obj = inv_pose(robot.fk(q0)) @ T_obj0
    scene.set_object_pose(T_obj0)
    # the constraint's parent frame is relative to the tool link's centre of mass frame
    st = pb.getLinkState(robot.body, robot.tool_link, computeForwardKinematics=1, physicsClientId=c)
    T_w_com, T_w_link = pose_from_pq(st[0], st[1]), pose_from_pq(st[4], st[5])
    p, q = pq_from_pose(np.linalg.inv(T_w_com) @ T_w_link @ robot.T_link_tool @ T_tool_obj)
    cid = pb.createConstraint(robot.body, robot.tool_link, moving, -1, pb.JOINT_FIXED, [0, 0, 0],
                              parentFramePosition=p.tolist(), childFramePosition=[0, 0, 0],
                              parentFrameOrientation=q.tolist(), childFrameOrientation=[0, 0, 0, 1],
                              physicsClientId=c)
    pb.changeConstraint(cid, maxForce=cfg.grasp_max_force_n, physicsClientId=c)
    held = _hold_other_joints(robot, set(robot.arm_joints))
    arm_links = set(scene.checker.arm_links)
    # the real PR2's arms are counterbalanced by springs, the Panda's controller compensates gravity
    # ([execution] counterbalance): the arm links' weight (not the object's) is cancelled with an upward
    # force at each link's centre of mass
    comp = ([(j, pb.getDynamicsInfo(robot.body, j, physicsClientId=c)[0] * 9.81) for j in sorted(arm_links)]
            if robot.spec.counterbalance else [])
    return _Rig(scene, cid, held, [(j, f) for j, f in comp if f > 0], arm_links, set(scene.env), T_obj0, T_tool_obj,
                robot.model(), goal_on_reference)


def _release(task, rig: _Rig) -> None:
    """Remove the grasp constraint and open the gripper just clear of the object (6 mm: the fingers were
    not planned wider)."""
    robot, c = rig.scene.robot, rig.scene.robot.client
    pb.removeConstraint(rig.cid, physicsClientId=c)
    fj = robot.gripper_joints
    if fj:
        a_open = robot.gripper_values(task.gripper_opening_m + 0.006)
        pb.setJointMotorControlArray(robot.body, fj, pb.POSITION_CONTROL, targetPositions=list(a_open),
                                     forces=[50.0] * len(fj), physicsClientId=c)


def _control_step(rig: _Rig, cfg: ExecConfig, q_cmd, qd_cmd) -> None:
    """Command the arm, counterbalance its links, step the physics once."""
    robot = rig.scene.robot
    c, n = robot.client, len(robot.arm_joints)
    pb.setJointMotorControlArray(robot.body, robot.arm_joints, pb.POSITION_CONTROL, targetPositions=list(q_cmd),
                                 targetVelocities=list(qd_cmd), forces=list(robot.limits.effort),
                                 positionGains=[cfg.position_gain] * n, velocityGains=[cfg.velocity_gain] * n,
                                 physicsClientId=c)
    if rig.comp:
        states = pb.getLinkStates(robot.body, [j for j, _ in rig.comp], physicsClientId=c)
        for (j, f), ls in zip(rig.comp, states):
            pb.applyExternalForce(robot.body, j, [0.0, 0.0, f], ls[0], pb.WORLD_FRAME, physicsClientId=c)
    pb.stepSimulation(physicsClientId=c)


@dataclass
class _Monitor:
    """What is watched at every physics step: contacts of the object and of the arm with the scene, the
    joint tracking error while the trajectory runs, and the object's tilt."""

    task: object
    rig: _Rig
    contacts: dict = field(default_factory=dict)
    max_arm_pen: float = 0.0
    max_track: float = 0.0
    max_tilt: float = 0.0
    arm_contact_steps: int = 0
    release_contact_steps: int = 0
    pen_by_phase: dict = field(default_factory=dict)
    force_by_phase: dict = field(default_factory=dict)
    last_force: float = 0.0
    last_track: float = 0.0
    last_lag: float = 0.0  # distance (m) of the object from where the commanded arm would hold it
    last_wrench: tuple = (np.zeros(3), np.zeros(3))  # the scene's contact force (N) on the object, moment (N m)
    last_pen: float = 0.0  # the object's deepest penetration (m) at this step
    last_pen_body: str = ""  # the scene body of that penetration
    last_arm_force: float = 0.0  # summed normal force (N) of the arm's contacts with the scene
    last_arm_pair: tuple = ("", "")  # (arm link, scene body) of the last of those contacts
    arm_touching: bool = False  # the arm touches the scene at this step
    max_lag: float = 0.0

    def _record(self, key: str, cp, depth: float, normal: bool) -> None:
        d = self.contacts.setdefault(key, {"steps": 0, "max_depth_m": 0.0, "max_normal_force_n": 0.0, "normal": None})
        d["steps"] += 1
        if normal and depth >= d["max_depth_m"]:
            d["normal"] = [round(x, 3) for x in cp[7]]
        d["max_depth_m"] = max(d["max_depth_m"], depth)
        d["max_normal_force_n"] = max(d["max_normal_force_n"], float(cp[9]))

    def step(self, phase: Phase, q_cmd, tracking: bool) -> None:
        scene, c = self.rig.scene, self.rig.scene.robot.client
        robot = scene.robot
        self.last_track = 0.0
        if tracking:
            q_now = np.array([s[0] for s in pb.getJointStates(robot.body, robot.arm_joints, physicsClientId=c)])
            self.last_track = float(np.abs(q_now - q_cmd).max())
            self.max_track = max(self.max_track, self.last_track)
        force = pen = 0.0
        F, M, p_obj = np.zeros(3), np.zeros(3), None
        for cp in pb.getContactPoints(bodyA=scene.moving, physicsClientId=c):
            if cp[2] in self.rig.env:
                depth = max(0.0, -cp[8])
                self._record(f"{self.task.moving.name}-{scene.names.get(cp[2], cp[2])}", cp, depth, True)
                if depth > pen:
                    self.last_pen_body = scene.names.get(cp[2], str(cp[2]))
                pen, force = max(pen, depth), force + float(cp[9])
                if p_obj is None:
                    p_obj = np.array(pb.getBasePositionAndOrientation(scene.moving, physicsClientId=c)[0])
                f = np.array(cp[7]) * float(cp[9])  # the normal on the scene body points at the object
                F += f
                M += np.cross(np.array(cp[5]) - p_obj, f)
        self.last_force, self.last_pen = force, pen
        self.last_wrench = (F, M)
        self.last_lag = 0.0
        if force > 0.0 and tracking:
            T_cmd = robot.fk(q_cmd) @ self.rig.T_tool_obj
            self.last_lag = float(np.linalg.norm(_object_pose(self.rig)[:3, 3] - T_cmd[:3, 3]))
            self.max_lag = max(self.max_lag, self.last_lag)
        key = str(phase)
        self.pen_by_phase[key] = max(self.pen_by_phase.get(key, 0.0), pen)
        self.force_by_phase[key] = max(self.force_by_phase.get(key, 0.0), force)
        self.last_arm_force, self.last_arm_pair, self.arm_touching = 0.0, ("", ""), False
        for cp in pb.getContactPoints(bodyA=robot.body, physicsClientId=c):
            if cp[2] in self.rig.env and cp[3] in self.rig.arm_links and cp[8] <= 0.0:  # touching, not near
                self.arm_touching = True
                self.last_arm_force += float(cp[9])
                self.last_arm_pair = (robot.link_name.get(cp[3], str(cp[3])), scene.names.get(cp[2], str(cp[2])))
                depth = max(0.0, -cp[8])
                self.max_arm_pen = max(self.max_arm_pen, depth)
                self._record(f"{robot.name}/{robot.link_name.get(cp[3], cp[3])}-{scene.names.get(cp[2], cp[2])}", cp,
                             depth, False)
        if phase is Phase.RELEASED:
            self.release_contact_steps += self.arm_touching
        else:
            self.arm_contact_steps += self.arm_touching
        if self.task.tilt_limit_deg is not None:
            self.max_tilt = max(self.max_tilt, _tilt_deg(_object_pose(self.rig)))


def _mm_from_goal(task, rig: _Rig) -> float:
    """How far (mm) the object's origin is from the goal's, in the executed world."""
    return 1000 * float(np.linalg.norm(_object_pose(rig)[:3, 3] - task.T_world_goal[:3, 3]))


def _held_off(task, cfg: ExecConfig, mon: "_Monitor", goal_err) -> str:
    """The jam of an object that the trajectory brought to its end off its goal, pressed against the scene
    (the compliance took up the push, so the arm was never held back); else ""."""
    mm, deg = goal_err[0] * 1000, goal_err[1]
    touching = mon.last_force > 0.0 or mon.last_pen > 0.0
    if not touching or (mm <= cfg.goal_tol_m * 1000 and deg <= cfg.goal_tol_deg):
        return ""
    return (f"the {task.moving.name} ended {mm:.1f} mm / {deg:.1f} deg off its goal, held there by the "
            f"{mon.last_pen_body or 'scene'} ({mon.last_force:.0f} N of contact force): the arm stopped there")


def _pressed_in(task, mon: "_Monitor", rig: _Rig, cfg: ExecConfig) -> str:
    left_mm = _mm_from_goal(task, rig)
    return (f"the {task.moving.name} pressed {1000 * mon.last_pen:.2f} mm into the {mon.last_pen_body} "
            f"{left_mm:.0f} mm before the goal with {mon.last_force:.0f} N of contact force (more than "
            f"{1000 * cfg.jam_penetration_m:.1f} mm): the arm stopped")


def _jam_reason(task, mon: "_Monitor", rig: _Rig, cfg: ExecConfig, jam_steps: int) -> str:
    """The reason a jam gives, with its numbers, once it has lasted ``jam_time_s``; else ""."""
    if jam_steps < max(1, int(round(cfg.jam_time_s * cfg.physics_hz))):
        return ""
    left_mm = _mm_from_goal(task, rig)
    if mon.last_lag > cfg.jam_lag_m:
        return (f"the {task.moving.name} met the {task.reference.name} {left_mm:.0f} mm before the goal with "
                f"{mon.last_force:.0f} N of contact force, held {1000 * mon.last_lag:.1f} mm back from where the "
                f"arm was taking it (more than {1000 * cfg.jam_lag_m:.0f} mm for {cfg.jam_time_s:.2f} s): "
                f"the arm stopped")
    return (f"the arm fell {mon.last_track:.3f} rad behind its command {left_mm:.0f} mm before the goal (more than "
            f"{cfg.jam_tracking_rad:.3f} rad for {cfg.jam_time_s:.2f} s): the arm stopped")


def _pose_err(T: np.ndarray, T_goal: np.ndarray) -> tuple[float, float]:
    return (float(np.linalg.norm(T[:3, 3] - T_goal[:3, 3])),
            float(np.degrees(rotation_angle(T[:3, :3].T @ T_goal[:3, :3]))))


def _displacement(body, T: np.ndarray, T_goal: np.ndarray) -> float:
    """The farthest (m) any vertex of ``body``'s convex pieces is between poses ``T`` and ``T_goal``."""
    P = np.concatenate([np.asarray(p, dtype=float) for p in body.pieces])
    D = T[:3, :3] - T_goal[:3, :3]
    return float(np.linalg.norm(P @ D.T + (T[:3, 3] - T_goal[:3, 3]), axis=1).max())


def _verdict(task, cfg: ExecConfig, m: ExecutionMetrics) -> list[str]:
    """Every failed check, as one clause each (none: success)."""
    if m.jam:  # the arm stopped short: the jam's own numbers say where
        return [m.jam]
    fails = []
    if m.goal_error_mm > cfg.goal_tol_m * 1000 or m.goal_error_deg > cfg.goal_tol_deg:
        fails.append(f"object {m.goal_error_mm:.1f} mm / {m.goal_error_deg:.1f} deg from the goal "
                     f"(tolerance {cfg.goal_tol_m * 1000:.0f} mm / {cfg.goal_tol_deg:.0f} deg)")
    if m.rest_displacement_mm is not None and m.rest_displacement_mm > cfg.rest_tol_m * 1000:
        fails.append(f"after release a point of the object moved {m.rest_displacement_mm:.1f} mm from where it was "
                     f"let go and from the goal (tolerance {cfg.rest_tol_m * 1000:.0f} mm; it rests "
                     f"{m.rest_error_mm:.1f} mm / {m.rest_error_deg:.1f} deg from the goal)")
    if m.max_penetration_mm > cfg.max_penetration_m * 1000:
        fails.append(f"the object penetrated the scene {m.max_penetration_mm:.2f} mm (more than "
                     f"{cfg.max_penetration_m * 1000:.1f} mm)")
    if m.arm_scene_contact_steps:
        fails.append(f"the arm touched the scene in {m.arm_scene_contact_steps} physics steps")
    if m.max_tilt_deg is not None and m.max_tilt_deg > task.tilt_limit_deg:
        fails.append(f"the {task.moving.name} tilted {m.max_tilt_deg:.1f} deg > {task.tilt_limit_deg:.0f} deg")
    return fails


def _metrics(task, cfg: ExecConfig, rig: _Rig, mon: _Monitor, goal_err, T_end, T_put, t_traj: float, n_steps: int,
             wall_s: float, released: bool) -> ExecutionMetrics:
    goal_err = _pose_err(T_end, task.T_world_goal) if goal_err is None else goal_err
    rest = _pose_err(T_end, task.T_world_goal) if released else None
    disp = (min(_displacement(task.moving, T_end, T_put), _displacement(task.moving, T_end, task.T_world_goal))
            if released else None)
    tilt = task.tilt_limit_deg is not None
    return ExecutionMetrics(
        trajectory_s=round(t_traj, 3), simulated_s=round(n_steps * (1.0 / cfg.physics_hz), 3),
        wall_s=round(wall_s, 2), physics_hz=cfg.physics_hz, max_tracking_error_rad=round(mon.max_track, 5),
        goal_error_mm=round(goal_err[0] * 1000, 3), goal_error_deg=round(goal_err[1], 3),
        max_penetration_mm=round(max(mon.pen_by_phase.values(), default=0.0) * 1000, 3), arm_scene_contact_steps=int(mon.arm_contact_steps),
        arm_scene_contact_steps_after_release=int(mon.release_contact_steps),
        max_arm_penetration_mm=round(mon.max_arm_pen * 1000, 3),
        penetration_mm_by_phase={k: round(v * 1000, 3) for k, v in mon.pen_by_phase.items()},
        max_contact_force_n_by_phase={k: round(v, 2) for k, v in mon.force_by_phase.items()}, contacts=mon.contacts,
        released=released, held_joints=len(rig.held),
        rest_error_mm=None if rest is None else round(rest[0] * 1000, 3),
        rest_error_deg=None if rest is None else round(rest[1], 3),
        rest_displacement_mm=None if disp is None else round(disp * 1000, 3),
        max_tilt_deg=round(mon.max_tilt, 3) if tilt else None, tilt_limit_deg=task.tilt_limit_deg if tilt else None)


def _n_steps(task, traj: Trajectory, cfg: ExecConfig) -> int:
    """Physics steps of a run: the trajectory, the settling, and the standing-by after a release."""
    t_total = traj.duration_s + cfg.settle_s + (cfg.release_settle_s if task.release_at_goal else 0.0)
    return int(np.ceil(t_total * cfg.physics_hz))


def _check_jam(task, cfg: ExecConfig, rig: _Rig, mon: "_Monitor", jam_steps: int) -> tuple[str, int]:
    """(the jam's reason or "", the updated count of consecutive steps over a jam threshold)."""
    held_back = mon.last_force > cfg.jam_contact_n and mon.last_lag > cfg.jam_lag_m
    over = held_back or mon.last_track > cfg.jam_tracking_rad
    jam_steps = jam_steps + 1 if over else 0
    jam = _jam_reason(task, mon, rig, cfg, jam_steps)
    if not jam and mon.arm_touching:
        link, body = mon.last_arm_pair
        jam = (f"the arm's {link} met the {body} {_mm_from_goal(task, rig):.0f} mm before the goal, with "
               f"{mon.last_arm_force:.0f} N of contact force: the arm stopped")
    if not jam and mon.last_pen > cfg.jam_penetration_m:
        jam = _pressed_in(task, mon, rig, cfg)
    return jam, jam_steps


def _run(task, traj: Trajectory, cfg: ExecConfig, rig: _Rig, rec: ExecutionRecorder | None, progress,
         track: list):
    """The control loop: the trajectory, then ``settle_s`` holding at its end, then (tasks that let go)
    the release and ``release_settle_s`` standing by. The goal error is measured when the settling ends.
    The trajectory runs on its own clock ``tau``, which slows down while the object is pressed against the
    scene (``ExecConfig.contact_slowdown_n``), so that the compliance has time to give way.
    ``track`` receives (time, T_world_object) at the video's frame rate. Returns the metrics."""
    dt = 1.0 / cfg.physics_hz
    t_traj = traj.duration_s
    n_est = _n_steps(task, traj, cfg)
    mon = _Monitor(task, rig, max_tilt=_tilt_deg(rig.T_obj0))
    phase, goal_err, hold = Phase.MOVING, None, np.zeros(len(rig.scene.robot.arm_joints))
    every = max(1, int(round(cfg.physics_hz / cfg.fps)))
    jam, jam_steps, stop_at, t_end = "", 0, None, None
    # after a jam: the trajectory's clock backing off from tau_jam (None: the arm stays at q_jam)
    tau_back, tau_jam, q_jam = None, 0.0, None
    adm, T_put, tau = Admittance(cfg.compliance), None, 0.0
    t_wall = time.perf_counter()
    k = 0
    for k in range(int(cfg.max_slowdown * n_est) + 1):
        t = k * dt
        moving = not jam and tau <= t_traj
        if jam:  # back off, then hold there, for settle_s in all, then end
            if tau_back is not None:
                tau_back = max(tau_back - dt, tau_jam - cfg.jam_backoff_s, 0.0)
                q_cmd, qd_cmd = traj.at(tau_back)
                q_cmd, qd_cmd = _comply(rig, adm, q_cmd, hold, None, dt, False), -qd_cmd
            else:
                q_cmd, qd_cmd = q_jam, hold
            if t >= stop_at:
                break
        elif moving:
            rate = max(1.0 / cfg.max_slowdown, 1.0 / (1.0 + mon.last_force / cfg.contact_slowdown_n))
            q_cmd, qd_cmd = traj.at(tau)
            qd_cmd = qd_cmd * rate
            tau += dt * rate
        else:
            t_end = t if t_end is None else t_end
            q_cmd, qd_cmd = traj.q[-1], hold
            if phase is Phase.MOVING:  # the trajectory is done: hold the object at the goal
                phase = Phase.HOLDING
            if phase is Phase.HOLDING and t >= t_end + cfg.settle_s:
                goal_err = _pose_err(_object_pose(rig), _goal(task, rig, _comply(rig, adm, q_cmd, hold, None, dt, False)))
                jam = _held_off(task, cfg, mon, goal_err)
                if jam:  # not at its goal and held there by the scene: a jam, and no release
                    log.warning("%s: %s", task.name, jam)
                    break
                if not task.release_at_goal:
                    break
                T_put = _object_pose(rig)  # where it is let go
                _release(task, rig)
                phase = Phase.RELEASED
            elif phase is Phase.RELEASED and t >= t_end + cfg.settle_s + cfg.release_settle_s:
                break
        if not jam:
            q_cmd = _comply(rig, adm, q_cmd, qd_cmd, mon.last_wrench, dt, update=moving)
        _control_step(rig, cfg, q_cmd, qd_cmd)
        mon.step(phase, q_cmd, moving)
        if phase is not Phase.RELEASED and not jam:
            jam, jam_steps = _check_jam(task, cfg, rig, mon, jam_steps)
            if jam:
                log.warning("%s: %s", task.name, jam)
                # back off along the trajectory, so that the arm stops without pressing on
                tau_jam, tau_back, q_jam = tau, (tau if moving else None), q_cmd
                stop_at = t + cfg.settle_s
        if k % every == 0:
            track.append((t, _object_pose(rig)))
        if rec is not None:
            rec.step(rig.scene, k, t, phase)
        if progress is not None and k % 60 == 0:
            progress(min(k + 1, n_est), n_est)
    if goal_err is None and not jam:  # the run hit its step limit: judge where the object is
        goal_err = _pose_err(_object_pose(rig), _goal(task, rig, q_cmd))
    m = _metrics(task, cfg, rig, mon, goal_err, _object_pose(rig), T_put, t_traj, k + 1, time.perf_counter() - t_wall,
                 phase is Phase.RELEASED)
    return dataclasses.replace(m, jam=jam, goal_on_reference=rig.goal_on_reference, max_lag_mm=round(mon.max_lag * 1000, 3),
                               compliance_offset_mm=round(adm.max_offset_m * 1000, 3),
                               compliance_offset_deg=round(float(np.degrees(adm.max_offset_rad)), 3))


def _goal(task, rig: _Rig, q_cmd: np.ndarray) -> np.ndarray:
    """Where the object must be when the settling ends. A goal on the reference body is where that body
    really is (the executed world). A goal in free space is where the arm, at its commanded end, holds the
    object by the grasp it closed: a grasp off its model (or a reference-body error carried in the grasp
    of an object that started on it) moves the object there and is no failure of the task."""
    return task.T_world_goal if rig.goal_on_reference else rig.model.fk(q_cmd) @ rig.T_tool_obj


def _comply(rig: _Rig, adm: Admittance, q_cmd, qd_cmd, wrench, dt: float, update: bool) -> np.ndarray:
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
    the video's frames are rendered (after the physics, :mod:`pipeline.execution_video`). With ``cfg.T_refbody_error`` the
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
        rig = _setup(task, traj, cfg, c, T_world_error)
        if cfg.video and out_dir is not None:
            rec = ExecutionRecorder(task, cfg, out_dir, ghost_world)
        track: list = []
        m = _run(task, traj, cfg, rig, rec, progress, track)
        video, keys = (None, None) if rec is None else rec.finish(rig.scene, render_progress)
        n_frames = 0 if rec is None else rec.n_frames
        codec = None if rec is None else rec.codec
        fails = _verdict(task, cfg, m)
        return ExecutionReport(not fails, "; ".join(fails), m, video, keys, n_frames, codec,
                               np.array([t for t, _ in track]), np.array([T for _, T in track]))
    except pb.error as e:
        raise ExecutionError(f"{task.name}: PyBullet failed during execution: {e}") from e
    finally:
        if rec is not None:
            rec.close()
        pb.disconnect(c)
