"""IK benchmark on random reachable targets: the Pinocchio DLS IK (:mod:`robots.kinematics`) against the
hand-written numpy chain it replaced (:mod:`pipeline.benchmarks.numpy_chain`, kept here as the baseline)
and PyBullet's own ``calculateInverseKinematics`` (with restarts and the same success check), all in the
same run, on the same targets; plus FK and Jacobian times of both chains."""
from __future__ import annotations

import time

import numpy as np

from pipeline.core.bullet import pb
from mocap_io.transforms import pq_from_pose
from robots.kinematics import IKConfig
from robots.robot import Robot
from robots.robot_file import resolve_robot
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.numpy_chain import CHAIN_IK, chain_from_urdf

__all__ = ["ik_benchmark"]


def _pybullet_ik(robot: Robot, T_world_tool: np.ndarray, rng: np.random.Generator, cfg: IKConfig,
                 restarts: int) -> tuple[bool, int]:
    """PyBullet IK on the whole robot, non-arm joints heavily damped, random restarts; success is checked
    with the same criterion as ours (pose error and joint limits, held joints held)."""
    c, body, kin = robot.client, robot.body, robot.kin
    movable = [j for j in range(pb.getNumJoints(body, physicsClientId=c))
               if pb.getJointInfo(body, j, physicsClientId=c)[2] != pb.JOINT_FIXED]
    arm_pos = [movable.index(j) for j in robot.arm_joints]
    damping = [100.0] * len(movable)
    for k in arm_pos:
        damping[k] = 0.01
    p, q = pq_from_pose(T_world_tool @ np.linalg.inv(robot.T_link_tool))  # PyBullet solves for the link
    for attempt in range(restarts + 1):
        robot.set_arm(kin.random_q(rng))
        sol = pb.calculateInverseKinematics(body, robot.tool_link, p.tolist(), q.tolist(), jointDamping=damping,
                                            maxNumIterations=200, residualThreshold=1e-6, physicsClientId=c)
        qa = np.array([sol[k] for k in arm_pos])
        qa = np.where(kin.continuous, (qa + np.pi) % (2 * np.pi) - np.pi, qa)
        e = kin.pose_error(robot.T_base_world @ T_world_tool, kin.fk(qa))
        if (np.linalg.norm(e[:3]) <= cfg.pos_tol_m and np.linalg.norm(e[3:]) <= cfg.rot_tol_rad
                and kin.within_limits(qa)):
            return True, attempt + 1
    return False, restarts + 1


def _per_call_us(f, qs) -> float:
    t0 = time.perf_counter()
    for q in qs:
        f(q)
    return (time.perf_counter() - t0) / len(qs) * 1e6


def _run(name, solve, targets, progress) -> dict:
    """``solve(T) -> (ok, attempts)`` on every target, timed one call at a time."""
    r = {"ok": [], "time_s": [], "attempts": []}
    for i, T in enumerate(targets):
        t0 = time.perf_counter()
        ok, att = solve(T)
        r["time_s"].append(time.perf_counter() - t0)
        r["ok"].append(ok)
        r["attempts"].append(att)
        if progress:
            progress(name, i + 1, len(targets))
    return r


def ik_benchmark(n_targets: int = 500, seed: int = 0, baseline: bool = True, baseline_restarts: int = 30,
                 robot_name: str = "pr2", progress=None) -> dict:
    """Random reachable targets: uniform configurations within the joint limits, their FK poses; IK
    starts from random configurations (never the answer). ``baseline``: also PyBullet's IK."""
    rng = np.random.default_rng(seed)
    spec = resolve_robot(robot_name)
    client = pb.connect(pb.DIRECT)
    try:
        robot = Robot.load(client, spec, np.eye(4))
        kin, cfg = robot.kin, IKConfig()
        chain = chain_from_urdf(spec.urdf, None, spec.tool_link, list(spec.arm_joints), robot.fixed)
        T_off = robot.T_link_tool
        qs = [kin.random_q(rng) for _ in range(n_targets)]
        targets = [robot.fk(q) for q in qs]
        timing = {"fk_us": {"pinocchio": _per_call_us(kin.fk, qs), "numpy_chain": _per_call_us(chain.fk, qs)},
                  "jacobian_us": {"pinocchio": _per_call_us(kin.jacobian, qs),
                                  "numpy_chain": _per_call_us(chain.jacobian, qs)}}

        def within(q):
            return q is not None and kin.within_limits(q)

        def ours(T):
            r = robot.ik(T, rng, cfg=cfg)
            return bool(r.success and within(r.q)), r.attempts

        ccfg = CHAIN_IK

        def old(T):
            r = chain.ik(robot.T_base_world @ T @ np.linalg.inv(T_off), rng, cfg=ccfg)
            return bool(r.success and within(r.q)), r.attempts

        res = {"pinocchio": _run("pinocchio DLS", ours, targets, progress),
               "numpy_chain": _run("numpy chain DLS", old, targets, progress)}
        if baseline:
            res["pybullet"] = _run("pybullet", lambda T: _pybullet_ik(robot, T, rng, cfg, baseline_restarts),
                                   targets, progress)
    finally:
        pb.disconnect(client)
    return _summary(res, timing, n_targets, seed, spec.name, cfg)


def _summary(res: dict, timing: dict, n_targets: int, seed: int, robot: str, cfg: IKConfig) -> dict:
    summary = {"robot": robot, "n_targets": n_targets, "seed": seed, "machine": machine_info(),
               "success_criterion": {"pos_tol_m": cfg.pos_tol_m, "rot_tol_rad": cfg.rot_tol_rad,
                                     "joint_limits": True},
               "target": {"success_rate": 1.0, "median_time_ms": 0.5},
               "kinematics": timing, "methods": {}}
    for name, r in res.items():
        t = np.array(r["time_s"])
        summary["methods"][name] = {
            "success_rate": float(np.mean(r["ok"])), "mean_time_ms": float(t.mean() * 1e3),
            "median_time_ms": float(np.median(t) * 1e3), "p95_time_ms": float(np.percentile(t, 95) * 1e3),
            "mean_attempts": float(np.mean(r["attempts"]))}
    m = summary["methods"]
    p = m["pinocchio"]
    summary["speedup_median_time"] = {k: m[k]["median_time_ms"] / p["median_time_ms"] for k in m if k != "pinocchio"}
    summary["speedup_kinematics"] = {k: v["numpy_chain"] / v["pinocchio"] for k, v in timing.items()}
    summary["meets_target"] = bool(p["success_rate"] >= 1.0 and p["median_time_ms"] <= 0.5)
    return summary
