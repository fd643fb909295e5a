"""What execution watches at every physics step: contacts of the object and of the arm with the scene, the
joint tracking error while the trajectory runs, the object's lag behind the commanded arm, and its tilt."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.core.bullet import pb
from pipeline.execution.config import Phase
from pipeline.execution.rig import Rig, object_pose, tilt_deg

__all__ = ["Monitor"]


@dataclass
class Monitor:
    """What is watched at every physics step: contacts of the object and of the arm with the scene, the
    joint tracking error while the trajectory runs, and the object's tilt."""

    task: object
    rig: Rig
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
            self.last_lag = float(np.linalg.norm(object_pose(self.rig)[:3, 3] - T_cmd[:3, 3]))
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
            self.max_tilt = max(self.max_tilt, tilt_deg(object_pose(self.rig)))

