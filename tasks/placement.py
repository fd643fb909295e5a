"""Where should a robot stand for a task? A search over base poses that reach the start, the passage
(every demonstrated pose, with a continuous arm motion) and the goal, collision-free, with the object held.

Candidates face the passage from around the direction the task's default robot approaches it, at several
distances and (for a robot that can stand on a pedestal) heights; each is scored by IK of the start and
goal (with the object attached, collision-free) and by tracking the demonstrated path with
:func:`tasks.reach.track_path_from_any`. The most comfortable candidate that passes wins (its joints
farthest from their limits along the path).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from mocap_io.transforms import inv_pose, make_pose, rpy_to_matrix
from pipeline.bullet import pb
from robots.collision import PyBulletArmChecker
from .clearance import settle_free
from .reach import comfort, start_goal_configurations, track_path_from_any
from .scene import build_scene, pedestal
from .task import Task

__all__ = ["PlacementConfig", "PlacementResult", "place_robot"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlacementConfig:
    """The candidate grid: horizontal distances of the base from the passage (m), turns of the approach
    direction about the vertical (deg), heights of the passage above the base (m; 0 and up puts a raised
    base on a pedestal), and how many path poses are tracked."""

    distances_m: tuple = (0.45, 0.55, 0.35, 0.65)
    turns_deg: tuple = (0.0, -25.0, 25.0, -50.0, 50.0)
    heights_above_base_m: tuple = (0.25, 0.4, 0.1, 0.55)
    path_poses: int = 30
    max_step_rad: float = 0.35


@dataclass(frozen=True)
class PlacementResult:
    """The chosen base pose (``T_world_base``), its comfort (0 = a joint at a limit, 1 = mid-range), and how
    many candidates were tried."""

    T_world_base: np.ndarray
    comfort: float
    tried: int
    passed: int


def _candidates(task: Task, focus: np.ndarray, cfg: PlacementConfig):
    d0 = task.placements[0].T_world_base[:2, 3] - focus[:2] if task.placements else -np.array([1.0, 0.0])
    if np.linalg.norm(d0) < 1e-6:
        d0 = np.array([-1.0, 0.0])
    az0 = np.arctan2(d0[1], d0[0])
    for h in cfg.heights_above_base_m:
        for turn in cfg.turns_deg:
            for d in cfg.distances_m:
                az = az0 + np.radians(turn)
                xy = focus[:2] + d * np.array([np.cos(az), np.sin(az)])
                z = max(0.0, focus[2] - h)
                yaw = az + np.pi  # facing the passage
                yield make_pose(rpy_to_matrix(np.array([0.0, 0.0, yaw])), [xy[0], xy[1], z])


def _settled(task: Task, scene) -> Task:
    """The task with its start and goal just out of contact (a demonstration ends resting in the passage)."""
    T_s, _, _ = settle_free(scene, task.T_world_start)
    T_g, _, _ = settle_free(scene, task.T_world_goal)
    T_ref_world = inv_pose(task.T_world_ref)
    return replace(task, T_ref_start=T_ref_world @ T_s, T_ref_goal=T_ref_world @ T_g)


def place_robot(task: Task, T_ref_path: np.ndarray, rng: np.random.Generator, cfg: PlacementConfig = PlacementConfig(),
                say=lambda s: None) -> PlacementResult | None:
    """The best base pose for ``task.robot`` along the demonstrated object path ``T_ref_path`` (N, 4, 4) in
    the reference frame, or None when no candidate reaches start, passage and goal."""
    T_world_path = np.einsum("ij,njk->nik", task.T_world_ref, T_ref_path)
    idx = np.unique(np.linspace(0, len(T_world_path) - 1, cfg.path_poses).round().astype(int))
    path = T_world_path[idx]
    focus = np.mean(path[:, :3, 3], axis=0)
    c = pb.connect(pb.DIRECT)
    best, tried, passed = None, 0, 0
    try:
        scene = build_scene(task, c, with_robot=True)
        task = _settled(task, scene)
        scene.task = task
        robot = scene.robot
        ped0 = next((b for b, n in scene.names.items() if n == "pedestal"), None)
        for T_base in _candidates(task, focus, cfg):
            tried += 1
            if ped0 is not None:
                scene.obstacles.remove(ped0)
                pb.removeBody(ped0, physicsClientId=c)
                ped0 = None
            ped = pedestal(c, T_base)
            if ped is not None:
                scene.obstacles.append(ped)
                scene._env_cache = None
            robot.set_base(T_base)
            scene.checker = PyBulletArmChecker(robot, scene.env, scene.moving, task.T_tool_object,
                                               scene.penetration_tol_m, names=scene.names)
            sg = start_goal_configurations(scene, rng, n_solutions=3, max_tries=8)
            if not (sg["start"] and sg["goal"]):
                log.info("base at %s: no collision-free %s", np.round(T_base[:3, 3], 3).tolist(),
                         " or ".join(w for w in ("start", "goal") if not sg[w]))
            else:
                rep = track_path_from_any(scene, path, sg["start"], rng, cfg.max_step_rad)
                log.info("base at %s: %d/%d path poses tracked, %d arm collisions", np.round(T_base[:3, 3], 3).tolist(),
                         int(rep.ok.sum()), len(rep.ok), rep.arm_collisions)
                if rep.all_ok and rep.arm_collisions == 0:
                    passed += 1
                    L = robot.limits
                    score = min(comfort(q, L.lower, L.upper, L.continuous) for q in rep.qs)
                    say(f"  base at {np.round(T_base[:3, 3], 3).tolist()}: passes, comfort {score:.2f}")
                    if best is None or score > best[1]:
                        best = (T_base, score)
            if ped is not None:
                scene.obstacles.remove(ped)
                pb.removeBody(ped, physicsClientId=c)
                scene._env_cache = None
    finally:
        pb.disconnect(c)
    if best is None:
        return None
    return PlacementResult(best[0], float(best[1]), tried, passed)
