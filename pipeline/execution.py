"""Run a retimed trajectory on the simulated PR2 in PyBullet physics (the stand-in for the paper's
Section 5.4 robot runs), monitor it, and record the video (the execution issue, sections 2-3).

The world steps at ``physics_hz`` with gravity; the right arm follows the trajectory in position control
with the URDF's effort limits; every other joint is held where it is; the object is held by a fixed
constraint at the grasp with the gripper closed on it (the gripper-object contact pairs are filtered, as
in planning). Tasks that end by letting go (insert nut, hang tire) open the gripper and release the
constraint, then the object must stay where it was put, under gravity. Arm-scene contacts count as a
failure while the arm moves and holds; after the release (the opening fingers may brush the hub) they are
reported separately and the object's rest pose decides.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pybullet as pb

from mocap_io.transforms import pose_from_pq, pq_from_pose, rotation_angle
from .errors import ExecutionError
from .retiming import Trajectory

__all__ = ["ExecConfig", "ExecutionReport", "execute"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExecConfig:
    """Physics, control, success thresholds (the execution issue's numbers) and video settings."""

    physics_hz: float = 240.0
    position_gain: float = 0.6
    velocity_gain: float = 1.0
    settle_s: float = 0.5
    release_settle_s: float = 1.5
    grasp_max_force_n: float = 2000.0
    goal_tol_m: float = 0.002
    goal_tol_deg: float = 2.0
    rest_tol_m: float = 0.005
    rest_tol_deg: float = 3.0
    max_penetration_m: float = 0.002
    video: bool = True
    fps: float = 30.0
    size_wh: tuple = (640, 480)
    inset_wh: tuple = (256, 192)
    n_keyframes: int = 6


@dataclass(frozen=True)
class ExecutionReport:
    success: bool
    reason: str
    metrics: dict = field(default_factory=dict)
    video: Path | None = None
    keyframes: Path | None = None
    n_frames: int = 0


def _hold_other_joints(robot, arm: set) -> None:
    c, b = robot.client, robot.body
    idx = [j for j in range(pb.getNumJoints(b, physicsClientId=c))
           if pb.getJointInfo(b, j, physicsClientId=c)[2] != pb.JOINT_FIXED and j not in arm]
    cur = [s[0] for s in pb.getJointStates(b, idx, physicsClientId=c)]
    # held, not driven: the torso lift carries the whole upper body (its URDF effort would let it sink)
    pb.setJointMotorControlArray(b, idx, pb.POSITION_CONTROL, targetPositions=cur, forces=[1e4] * len(idx),
                                 physicsClientId=c)
    return idx


def _tilt_deg(T: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))


def execute(task, traj: Trajectory, cfg: ExecConfig = ExecConfig(), out_dir: Path | None = None,
            ghost_world: np.ndarray | None = None, progress=None) -> ExecutionReport:
    """Execute ``traj`` for ``task`` in a new DIRECT physics client; video and keyframes into ``out_dir``
    when ``cfg.video``. ``ghost_world`` (n, 3): the demonstrated object path, drawn in the video."""
    from tasks import build_scene
    from tasks.render import project, render

    from .video import VideoWriter, compose_frame, montage

    c = pb.connect(pb.DIRECT)
    writer = None
    try:
        scene = build_scene(task, c, with_robot=True, for_rendering=cfg.video, contact_breaking_threshold_m=None)
        robot, moving = scene.robot, scene.moving
        arm_links = set(scene.checker._arm)
        env = set(scene.env)
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(1.0 / cfg.physics_hz, physicsClientId=c)
        q0 = traj.q[0]
        robot.set_arm(q0)
        T_obj0 = robot.fk(q0) @ task.T_tool_object
        scene.set_object_pose(T_obj0)
        # the constraint's parent frame is relative to the tool link's centre of mass frame
        st = pb.getLinkState(robot.body, robot.tool_link, computeForwardKinematics=1, physicsClientId=c)
        T_w_com, T_w_link = pose_from_pq(st[0], st[1]), pose_from_pq(st[4], st[5])
        p, q = pq_from_pose(np.linalg.inv(T_w_com) @ T_w_link @ task.T_tool_object)
        cid = pb.createConstraint(robot.body, robot.tool_link, moving, -1, pb.JOINT_FIXED, [0, 0, 0],
                                  parentFramePosition=p.tolist(), childFramePosition=[0, 0, 0],
                                  parentFrameOrientation=q.tolist(), childFrameOrientation=[0, 0, 0, 1],
                                  physicsClientId=c)
        pb.changeConstraint(cid, maxForce=cfg.grasp_max_force_n, physicsClientId=c)
        held = _hold_other_joints(robot, set(robot.arm_joints))
        # the real PR2's arms are counterbalanced by springs: compensate the arm links' weight (not the
        # object's) with an upward force at each link's centre of mass
        comp = [(j, pb.getDynamicsInfo(robot.body, j, physicsClientId=c)[0] * 9.81) for j in sorted(arm_links)]
        comp = [(j, f) for j, f in comp if f > 0]
        effort = robot.limits.effort
        n = len(robot.arm_joints)
        dt = 1.0 / cfg.physics_hz
        t_traj = traj.duration_s
        t_total = t_traj + cfg.settle_s + (cfg.release_settle_s if task.release_at_goal else 0.0)
        n_steps = int(np.ceil(t_total * cfg.physics_hz))
        frame_every = max(1, int(round(cfg.physics_hz / cfg.fps)))
        key_steps = set(np.linspace(0, n_steps - 1, cfg.n_keyframes).round().astype(int).tolist()) if cfg.video else set()
        keyframes = []  # video frames (they carry their time and phase)
        if cfg.video and out_dir is not None:
            writer = VideoWriter(Path(out_dir) / "execution.mp4", cfg.physics_hz / frame_every, cfg.size_wh)
        ghost_px = None
        if ghost_world is not None and cfg.video:
            px, ok = project(np.asarray(ghost_world), task.camera, *cfg.size_wh)
            ghost_px = px[ok]
        contacts: dict = {}
        max_pen, max_arm_pen, max_track, max_tilt = 0.0, 0.0, 0.0, _tilt_deg(T_obj0)
        arm_contact_steps = release_contact_steps = 0
        phase = "moving"
        goal_err = rest_err = None
        t_wall = time.perf_counter()
        for k in range(n_steps):
            t = k * dt
            if t <= t_traj:
                q_cmd, qd_cmd = traj.at(t)
            else:
                q_cmd, qd_cmd = traj.q[-1], np.zeros(n)
                if phase == "moving" and t >= t_traj + cfg.settle_s:
                    T_o = pose_from_pq(*pb.getBasePositionAndOrientation(moving, physicsClientId=c))
                    goal_err = _pose_err(T_o, task.T_world_goal)
                    if task.release_at_goal:
                        pb.removeConstraint(cid, physicsClientId=c)
                        # open just clear of the object (6 mm): the fingers were not planned wider
                        a_open = robot.finger_angle_for_opening(task.gripper_opening_m + 0.006)
                        fj = [robot.joint_index[nm] for nm in ("r_gripper_l_finger_joint", "r_gripper_r_finger_joint")
                              if nm in robot.joint_index]
                        pb.setJointMotorControlArray(robot.body, fj, pb.POSITION_CONTROL, targetPositions=[a_open] * len(fj),
                                                     forces=[50.0] * len(fj), physicsClientId=c)
                        phase = "released"
                    else:
                        phase = "holding"
            pb.setJointMotorControlArray(robot.body, robot.arm_joints, pb.POSITION_CONTROL, targetPositions=list(q_cmd),
                                         targetVelocities=list(qd_cmd), forces=list(effort),
                                         positionGains=[cfg.position_gain] * n, velocityGains=[cfg.velocity_gain] * n,
                                         physicsClientId=c)
            if comp:
                states = pb.getLinkStates(robot.body, [j for j, _ in comp], physicsClientId=c)
                for (j, f), ls in zip(comp, states):
                    pb.applyExternalForce(robot.body, j, [0.0, 0.0, f], ls[0], pb.WORLD_FRAME, physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
            # monitoring
            q_now = np.array([s[0] for s in pb.getJointStates(robot.body, robot.arm_joints, physicsClientId=c)])
            if t <= t_traj:
                max_track = max(max_track, float(np.abs(q_now - q_cmd).max()))
            for cp in pb.getContactPoints(bodyA=moving, physicsClientId=c):
                if cp[2] in env:
                    depth = max(0.0, -cp[8])
                    key = f"{task.moving}-{scene.names.get(cp[2], cp[2])}"
                    d = contacts.setdefault(key, {"steps": 0, "max_depth_m": 0.0, "max_normal_force_n": 0.0, "normal": None})
                    d["steps"] += 1
                    if depth >= d["max_depth_m"]:
                        d["normal"] = [round(x, 3) for x in cp[7]]
                    d["max_depth_m"] = max(d["max_depth_m"], depth)
                    d["max_normal_force_n"] = max(d["max_normal_force_n"], float(cp[9]))
                    max_pen = max(max_pen, depth)
            arm_hit = False
            for cp in pb.getContactPoints(bodyA=robot.body, physicsClientId=c):
                if cp[2] in env and cp[3] in arm_links:
                    arm_hit = True
                    max_arm_pen = max(max_arm_pen, max(0.0, -cp[8]))
                    key = f"pr2/{robot.link_name.get(cp[3], cp[3])}-{scene.names.get(cp[2], cp[2])}"
                    d = contacts.setdefault(key, {"steps": 0, "max_depth_m": 0.0, "max_normal_force_n": 0.0, "normal": None})
                    d["steps"] += 1
                    d["max_depth_m"] = max(d["max_depth_m"], max(0.0, -cp[8]))
                    d["max_normal_force_n"] = max(d["max_normal_force_n"], float(cp[9]))
            if phase == "released":
                release_contact_steps += arm_hit
            else:
                arm_contact_steps += arm_hit
            T_o = None
            if task.tilt_limit_deg is not None or (k % frame_every == 0 and cfg.video):
                T_o = pose_from_pq(*pb.getBasePositionAndOrientation(moving, physicsClientId=c))
            if task.tilt_limit_deg is not None:
                max_tilt = max(max_tilt, _tilt_deg(T_o))
            if cfg.video and (k % frame_every == 0 or k in key_steps):
                main = render(c, task.camera, *cfg.size_wh)
                inset = render(c, task.close_camera, *cfg.inset_wh)
                lines = [f"{task.name}  t = {t:5.2f} s", phase]
                frame = compose_frame(main, inset, lines, ghost_px)
                if writer is not None and k % frame_every == 0:
                    writer.write(frame)
                if k in key_steps:
                    keyframes.append(frame)
            if progress is not None and k % 60 == 0:
                progress(k + 1, n_steps)
        T_end = pose_from_pq(*pb.getBasePositionAndOrientation(moving, physicsClientId=c))
        if goal_err is None:
            goal_err = _pose_err(T_end, task.T_world_goal)
        if task.release_at_goal:
            rest_err = _pose_err(T_end, task.T_world_goal)
        metrics = {"trajectory_s": round(t_traj, 3), "simulated_s": round(n_steps * dt, 3),
                   "wall_s": round(time.perf_counter() - t_wall, 2), "physics_hz": cfg.physics_hz,
                   "max_tracking_error_rad": round(max_track, 5),
                   "goal_error_mm": round(goal_err[0] * 1000, 3), "goal_error_deg": round(goal_err[1], 3),
                   "max_penetration_mm": round(max_pen * 1000, 3), "arm_scene_contact_steps": int(arm_contact_steps),
                   "arm_scene_contact_steps_after_release": int(release_contact_steps),
                   "max_arm_penetration_mm": round(max_arm_pen * 1000, 3), "contacts": contacts,
                   "released": bool(task.release_at_goal), "held_joints": len(held)}
        if rest_err is not None:
            metrics.update(rest_error_mm=round(rest_err[0] * 1000, 3), rest_error_deg=round(rest_err[1], 3))
        if task.tilt_limit_deg is not None:
            metrics.update(max_tilt_deg=round(max_tilt, 3), tilt_limit_deg=task.tilt_limit_deg)
        fails = []
        if goal_err[0] > cfg.goal_tol_m or goal_err[1] > cfg.goal_tol_deg:
            fails.append(f"object {goal_err[0] * 1000:.1f} mm / {goal_err[1]:.1f} deg from the goal "
                         f"(tolerance {cfg.goal_tol_m * 1000:.0f} mm / {cfg.goal_tol_deg:.0f} deg)")
        if rest_err is not None and (rest_err[0] > cfg.rest_tol_m or rest_err[1] > cfg.rest_tol_deg):
            fails.append(f"after release the object rests {rest_err[0] * 1000:.1f} mm / {rest_err[1]:.1f} deg from the "
                         f"goal (tolerance {cfg.rest_tol_m * 1000:.0f} mm / {cfg.rest_tol_deg:.0f} deg)")
        if max_pen > cfg.max_penetration_m:
            fails.append(f"penetration {max_pen * 1000:.2f} mm > {cfg.max_penetration_m * 1000:.0f} mm")
        if arm_contact_steps:
            fails.append(f"the arm touched the scene in {arm_contact_steps} physics steps")
        if task.tilt_limit_deg is not None and max_tilt > task.tilt_limit_deg:
            fails.append(f"the {task.moving} tilted {max_tilt:.1f} deg > {task.tilt_limit_deg:.0f} deg")
        video = keys = None
        if writer is not None:
            video = writer.close()
            writer = None
            if keyframes:
                import cv2

                from mocap_io.atomic import atomic_write_bytes

                ok, buf = cv2.imencode(".png", cv2.cvtColor(montage(keyframes, 3), cv2.COLOR_RGB2BGR))
                if ok:
                    keys = atomic_write_bytes(Path(out_dir) / "keyframes.png", buf.tobytes())
        return ExecutionReport(not fails, "; ".join(fails), metrics, video, keys,
                               0 if video is None else int(np.ceil(n_steps / frame_every)))
    except pb.error as e:
        raise ExecutionError(f"{task.name}: PyBullet failed during execution: {e}") from e
    finally:
        if writer is not None:
            writer.abort()
        pb.disconnect(c)


def _pose_err(T: np.ndarray, T_goal: np.ndarray) -> tuple[float, float]:
    return (float(np.linalg.norm(T[:3, 3] - T_goal[:3, 3])),
            float(np.degrees(rotation_angle(T[:3, :3].T @ T_goal[:3, :3]))))
