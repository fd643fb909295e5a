"""The scene set up for execution: the robot at the trajectory's start, the object held by a fixed constraint
at the grasp, every other joint held, the arm's weight counterbalanced; one control step; the release."""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import inv_pose, pose_from_pq, pq_from_pose
from pipeline.core.bullet import pb
from pipeline.execution.config import ExecConfig
from pipeline.execution.retiming import Trajectory
from tasks import build_scene

__all__ = ["Rig", "setup_rig", "object_pose", "tilt_deg", "release", "control_step", "joint_state"]

log = logging.getLogger(__name__)


@dataclass
class Rig:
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


def tilt_deg(T: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip(T[2, 2], -1.0, 1.0))))


def object_pose(rig: Rig) -> np.ndarray:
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


def setup_rig(task, traj: Trajectory, cfg: ExecConfig, c: int, T_world_error: np.ndarray) -> Rig:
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
    return Rig(scene, cid, held, [(j, f) for j, f in comp if f > 0], arm_links, set(scene.env), T_obj0, T_tool_obj,
                robot.model(), goal_on_reference)


def release(task, rig: Rig) -> None:
    """Remove the grasp constraint and open the gripper just clear of the object (6 mm: the fingers were
    not planned wider)."""
    robot, c = rig.scene.robot, rig.scene.robot.client
    pb.removeConstraint(rig.cid, physicsClientId=c)
    fj = robot.gripper_joints
    if fj:
        a_open = robot.gripper_values(task.gripper_opening_m + 0.006)
        pb.setJointMotorControlArray(robot.body, fj, pb.POSITION_CONTROL, targetPositions=list(a_open),
                                     forces=[50.0] * len(fj), physicsClientId=c)


def control_step(rig: Rig, cfg: ExecConfig, q_cmd, qd_cmd) -> None:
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


def joint_state(rig: Rig) -> tuple[list, list]:
    """The arm's measured joint positions (rad) and velocities (rad/s) now."""
    robot = rig.scene.robot
    states = pb.getJointStates(robot.body, robot.arm_joints, physicsClientId=robot.client)
    return [s[0] for s in states], [s[1] for s in states]
