"""IK benchmark: success rate and time per call on random reachable targets, against PyBullet's own
``calculateInverseKinematics`` (with restarts and the same success check) in the same run."""
from __future__ import annotations

import time

import numpy as np

from pipeline.bullet import pb
from mocap_io.transforms import pq_from_pose
from robots.kinematics import IKConfig
from robots.pr2 import PR2
from .machine import machine_info

__all__ = ["ik_benchmark"]


def _pybullet_ik(robot: PR2, T_world_tool: np.ndarray, rng: np.random.Generator, cfg: IKConfig,
                 restarts: int) -> tuple[bool, int]:
    """PyBullet IK on the whole PR2, non-arm joints heavily damped, random restarts; success is checked
    with the same criterion as ours (pose error and joint limits, torso held)."""
    c, body = robot.client, robot.body
    movable = [j for j in range(pb.getNumJoints(body, physicsClientId=c))
               if pb.getJointInfo(body, j, physicsClientId=c)[2] != pb.JOINT_FIXED]
    arm_pos = [movable.index(j) for j in robot.arm_joints]
    damping = [100.0] * len(movable)
    for k in arm_pos:
        damping[k] = 0.01
    p, q = pq_from_pose(T_world_tool)
    for attempt in range(restarts + 1):
        robot.set_arm(robot.chain.random_q(rng))
        sol = pb.calculateInverseKinematics(body, robot.tool_link, p.tolist(), q.tolist(), jointDamping=damping,
                                            maxNumIterations=200, residualThreshold=1e-6, physicsClientId=c)
        qa = np.array([sol[k] for k in arm_pos])
        qa = np.where(robot.limits.continuous, (qa + np.pi) % (2 * np.pi) - np.pi, qa)
        e = robot.chain.pose_error(robot.T_base_world @ T_world_tool, robot.chain.fk(qa))
        if (np.linalg.norm(e[:3]) <= cfg.pos_tol_m and np.linalg.norm(e[3:]) <= cfg.rot_tol_rad
                and robot.chain.within_limits(qa)):
            return True, attempt + 1
    return False, restarts + 1


def ik_benchmark(n_targets: int = 500, seed: int = 0, baseline: bool = True, baseline_restarts: int = 30,
                 progress=None) -> dict:
    """Random reachable targets: uniform configurations within the joint limits, their FK poses; IK
    starts from random configurations (never the answer)."""
    rng = np.random.default_rng(seed)
    client = pb.connect(pb.DIRECT)
    try:
        robot = PR2.load(client, np.eye(4), 0.2)
        cfg = IKConfig()
        targets = [robot.fk(robot.chain.random_q(rng)) for _ in range(n_targets)]
        res = {"ours": {"ok": [], "time_s": [], "attempts": []}}
        for i, T in enumerate(targets):
            t0 = time.perf_counter()
            r = robot.ik(T, rng, cfg=cfg)
            res["ours"]["time_s"].append(time.perf_counter() - t0)
            res["ours"]["ok"].append(r.success and robot.chain.within_limits(r.q))
            res["ours"]["attempts"].append(r.attempts)
            if progress:
                progress("numpy DLS", i + 1, n_targets)
        if baseline:
            res["pybullet"] = {"ok": [], "time_s": [], "attempts": []}
            for i, T in enumerate(targets):
                t0 = time.perf_counter()
                ok, att = _pybullet_ik(robot, T, rng, cfg, baseline_restarts)
                res["pybullet"]["time_s"].append(time.perf_counter() - t0)
                res["pybullet"]["ok"].append(ok)
                res["pybullet"]["attempts"].append(att)
                if progress:
                    progress("pybullet", i + 1, n_targets)
    finally:
        pb.disconnect(client)
    summary = {"n_targets": n_targets, "seed": seed, "machine": machine_info(),
               "success_criterion": {"pos_tol_m": cfg.pos_tol_m, "rot_tol_rad": cfg.rot_tol_rad,
                                     "joint_limits": True},
               "methods": {}}
    for name, r in res.items():
        t = np.array(r["time_s"])
        summary["methods"][name] = {
            "success_rate": float(np.mean(r["ok"])), "mean_time_ms": float(t.mean() * 1e3),
            "median_time_ms": float(np.median(t) * 1e3), "p95_time_ms": float(np.percentile(t, 95) * 1e3),
            "mean_attempts": float(np.mean(r["attempts"]))}
    if "pybullet" in summary["methods"]:
        o, b = summary["methods"]["ours"], summary["methods"]["pybullet"]
        summary["speedup_mean_time"] = b["mean_time_ms"] / o["mean_time_ms"]
    return summary
