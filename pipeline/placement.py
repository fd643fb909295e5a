"""Where should a robot stand for a task? A search over base poses, judged by the planner itself.

Candidates face the passage from around the direction the task's default robot approaches it, at several
distances and (for a base on a pedestal) heights. A cheap screen keeps those with collision-free IK of
the start and the goal (the object held); the most comfortable of them (joints farthest from their
limits, :func:`tasks.reach.comfort`) are then planned with the learned constraints, and the first whose
trials all succeed, fastest, wins. The planner, not a replay of the demonstration, is the test: a nut
turned five times on its stud needs no five turns of the wrist when the learned constraint leaves the
turn free.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.bullet import pb
from robots.collision import PyBulletArmChecker
from tasks.reach import comfort, start_goal_configurations
from tasks.scene import build_scene, pedestal
from pipeline.learning.learn import LearnedConstraints
from pipeline.plan_stage import plan_task, settled_task
from pipeline.planning import CBiRRTConfig, PlanStatus

__all__ = ["PlacementConfig", "PlacementResult", "place_robot"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PlacementConfig:
    """The candidate grid: horizontal distances of the base from the passage (m), turns of the approach
    direction about the vertical (deg), heights of the passage above the base (m; a raised base stands on
    a pedestal); how many screened candidates are planned, with how many seeds and what timeout."""

    distances_m: tuple = (0.45, 0.55, 0.35, 0.65)
    turns_deg: tuple = (0.0, -25.0, 25.0, -50.0, 50.0)
    heights_above_base_m: tuple = (0.0, 0.1, 0.25, 0.4)
    planned: int = 6
    seeds: int = 3
    timeout_s: float = 15.0


@dataclass(frozen=True)
class PlacementResult:
    """The chosen base pose (``T_world_base``), its comfort at start and goal (0 = a joint at a limit, 1 =
    mid-range), its median planning time over the trial seeds, and the counts of the search."""

    T_world_base: np.ndarray
    comfort: float
    median_plan_s: float
    tried: int
    screened: int
    planned: int


def _candidates(task, focus: np.ndarray, cfg: PlacementConfig):
    d0 = task.placements[0].T_world_base[:2, 3] - focus[:2] if task.placements else np.array([-1.0, 0.0])
    if np.linalg.norm(d0) < 1e-6:
        d0 = np.array([-1.0, 0.0])
    az0 = np.arctan2(d0[1], d0[0])
    for h in cfg.heights_above_base_m:
        for turn in cfg.turns_deg:
            for d in cfg.distances_m:
                az = az0 + np.radians(turn)
                xy = focus[:2] + d * np.array([np.cos(az), np.sin(az)])
                yaw = az + np.pi  # facing the passage
                yield make_pose(rpy_to_matrix(np.array([0.0, 0.0, yaw])), [xy[0], xy[1], max(0.0, focus[2] - h)])


def _screen(task, focus: np.ndarray, cfg: PlacementConfig, rng: np.random.Generator) -> tuple[list, int]:
    """(comfort, T_world_base) of the candidates with collision-free start and goal IK, most comfortable
    first; and how many were tried."""
    c = pb.connect(pb.DIRECT)
    out, tried = [], 0
    try:
        scene = build_scene(task, c, with_robot=True)
        task = settled_task(task, scene)
        scene.task = task
        robot = scene.robot
        for T_base in _candidates(task, focus, cfg):
            tried += 1
            ped = pedestal(c, T_base)
            if ped is not None:
                scene.obstacles.append(ped)
            scene._env_cache = None
            robot.set_base(T_base)
            scene.checker = PyBulletArmChecker(robot, scene.env, scene.moving, task.T_tool_object,
                                               scene.penetration_tol_m, names=scene.names)
            sg = start_goal_configurations(scene, rng, n_solutions=2, max_tries=8, escalate=0)
            if sg["start"] and sg["goal"]:
                L = robot.limits
                score = min(comfort(sg[w][0], L.lower, L.upper, L.continuous) for w in ("start", "goal"))
                out.append((score, T_base))
            log.info("base at %s: %s", np.round(T_base[:3, 3], 3).tolist(),
                     "start and goal reached" if sg["start"] and sg["goal"] else
                     "no collision-free " + " or ".join(w for w in ("start", "goal") if not sg[w]))
            if ped is not None:
                scene.obstacles.remove(ped)
                pb.removeBody(ped, physicsClientId=c)
    finally:
        pb.disconnect(c)
    out.sort(key=lambda x: -x[0])
    return out, tried


def place_robot(task, learned: LearnedConstraints, rng: np.random.Generator, cfg: PlacementConfig = PlacementConfig(),
                say=lambda s: None) -> PlacementResult | None:
    """The best base pose for ``task.robot`` (its start and goal filled from ``learned``), or None when no
    screened candidate plans in every trial."""
    path = np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj)
    focus = np.mean(path[:, :3, 3], axis=0)
    screened, tried = _screen(task, focus, cfg, rng)
    say(f"{len(screened)}/{tried} candidate bases reach the start and the goal; planning the "
        f"{min(cfg.planned, len(screened))} most comfortable")
    best, planned = None, 0
    for score, T_base in screened[:cfg.planned]:
        planned += 1
        t = replace(task, robot=replace(task.robot, T_world_base=T_base))
        times = []
        for s in range(cfg.seeds):
            tp = plan_task(t, learned, cfg=CBiRRTConfig(timeout_s=cfg.timeout_s), seed=s)
            if tp.result.status is not PlanStatus.SUCCESS:
                break
            times.append(tp.result.time_s)
        ok = len(times) == cfg.seeds
        say(f"  base at {np.round(T_base[:3, 3], 3).tolist()} (comfort {score:.2f}): "
            + (f"planned {cfg.seeds}/{cfg.seeds}, median {np.median(times):.2f} s" if ok else
               f"failed a trial after {len(times)}"))
        if ok and (best is None or np.median(times) < best[2]):
            best = (T_base, score, float(np.median(times)))
    if best is None:
        return None
    return PlacementResult(best[0], best[1], best[2], tried, len(screened), planned)
