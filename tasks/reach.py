"""Can the robot do the task? IK of start and goal with the grasp, collision checks, and IK along the
demonstrated path with each solution close to its neighbour's (a continuous arm motion exists)."""
from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from mocap_io.transforms import wrap_to_pi
from robots.collision import PyBulletArmChecker
from robots.kinematics import IKConfig
from pipeline.core.errors import TaskFileError
from tasks.scene import Scene

__all__ = ["ReachReport", "joint_distance", "comfort", "start_goal_configurations", "GRASP_PENETRATION_TOL_M",
           "grasp_inside_object", "require_grasp_outside", "track_path", "track_path_from_any",
           "why_unreachable"]

log = logging.getLogger(__name__)


def joint_distance(q0: np.ndarray, q1: np.ndarray, continuous: np.ndarray) -> float:
    """Largest per-joint difference (rad), continuous joints compared modulo 2 pi."""
    d = np.asarray(q1) - np.asarray(q0)
    d = np.where(continuous, wrap_to_pi(d), d)
    return float(np.max(np.abs(d)))


@dataclass(frozen=True)
class ReachReport:
    """``qs`` (N, dof) IK solutions along ``T_world_obj`` (N, 4, 4); NaN rows failed."""

    qs: np.ndarray
    ok: np.ndarray
    max_step_rad: float
    worst_index: int
    arm_collisions: int

    @property
    def all_ok(self) -> bool:
        return bool(np.all(self.ok))


def comfort(q: np.ndarray, lower: np.ndarray, upper: np.ndarray, continuous: np.ndarray) -> float:
    """Distance (0 = at a limit, 1 = mid-range) of the joint nearest its limit; continuous joints ignored."""
    nc = ~continuous
    half = (upper[nc] - lower[nc]) / 2
    return float(np.min(1.0 - np.abs(q[nc] - (upper[nc] + lower[nc]) / 2) / half))


#: how deep (m) a finger holding the object may sit in it: a grasp closes on the surface, a few tenths of a
#: millimetre in; deeper is a grasp inside the object (a turned hand's fingers through a cup's handle)
GRASP_PENETRATION_TOL_M = 0.002


def grasp_inside_object(scene: Scene, q: np.ndarray) -> str:
    """Why the grasp at ``q`` is impossible (a holding link that deep inside the object), or "". Planning and
    execution leave the holding links out of the object's checks, so nothing else would notice."""
    link, depth = scene.checker.holding_penetration(q)
    if depth <= GRASP_PENETRATION_TOL_M:
        return ""
    task = scene.task
    p = task.robot
    key = f"[robots.{p.name}] T_tool_object" if p.T_tool_object is not None else "[grasp] T_tool_object"
    return (f"{task.source or task.name}: {key}: the grasp puts {link} {depth * 1000:.2f} mm inside the "
            f"{task.moving.name} (more than {GRASP_PENETRATION_TOL_M * 1000:g} mm): the fingers must close on its "
            "surface; move or turn the grasp, or give the opening (opening_m) the fingers need")


def require_grasp_outside(scene: Scene, q: np.ndarray) -> None:
    """Raise :class:`TaskFileError` when the grasp at ``q`` puts a finger inside the object."""
    why = grasp_inside_object(scene, q)
    if why:
        raise TaskFileError(why)


#: how many times ``max_tries`` more IK tries a start or goal gets when the first ones found no solution
ESCALATE = 3


def start_goal_configurations(scene: Scene, rng: np.random.Generator, n_solutions: int = 5,
                              max_tries: int = 40, escalate: int | None = None) -> dict[str, list[np.ndarray]]:
    """Distinct collision-free IK solutions of the task's start and goal object poses, the most
    comfortable first (largest distance of any joint from its limits). Where ``max_tries`` find none (a
    pose at the edge of the arm's collision-free reach, where most solutions put the upper arm into the
    torso), ``escalate`` (default ``ESCALATE``) times as many more are tried before the pose counts as
    unreachable; searches over many candidates (bases, grasps) pass 0."""
    task, robot, checker = scene.task, scene.robot, scene.checker
    out = {}
    for what, T_obj in (("start", task.T_world_start), ("goal", task.T_world_goal)):
        T_tool = task.tool_pose_for_object(T_obj)
        sols: list[np.ndarray] = []
        for k in range(max_tries * (1 + (ESCALATE if escalate is None else escalate))):
            if k >= max_tries and sols:
                break
            r = robot.ik(T_tool, rng, cfg=IKConfig(max_restarts=5))
            if r.success and not checker.in_collision(r.q):
                if all(joint_distance(r.q, s, robot.limits.continuous) > 0.1 for s in sols):
                    sols.append(r.q)
        L = robot.limits
        sols.sort(key=lambda q: -comfort(q, L.lower, L.upper, L.continuous))
        out[what] = sols[:n_solutions]
    return out


def why_unreachable(scene: Scene, T_world_obj: np.ndarray, rng: np.random.Generator, tries: int = 6) -> str:
    """Why no collision-free IK solution holds the object at ``T_world_obj``: how far outside the arm's reach
    the grasp pose is, or what the solutions collide with."""
    task, robot, checker = scene.task, scene.robot, scene.checker
    T_tool = task.tool_pose_for_object(T_world_obj)
    best, hits = None, {}
    for _ in range(tries):
        r = robot.ik(T_tool, rng, cfg=IKConfig(max_restarts=10))
        if not r.success:
            if best is None or r.pos_err_m + 0.1 * r.rot_err_rad < best.pos_err_m + 0.1 * best.rot_err_rad:
                best = r
            continue
        for c in checker.contacts(r.q):
            hits[f"{c.a} - {c.b}"] = max(hits.get(f"{c.a} - {c.b}", 0.0), c.depth_m)
    base = np.round(robot.T_world_base[:3, 3], 3).tolist()
    if hits:
        worst = sorted(hits.items(), key=lambda kv: -kv[1])[:2]
        return ("every IK solution collides: " + ", ".join(f"{k} ({v * 1000:.1f} mm deep)" for k, v in worst)
                + f"; move the {robot.name} base (now at {base} m)")
    if best is None:
        return "the IK solutions collide"
    return (f"{best.pos_err_m * 100:.1f} cm and {np.degrees(best.rot_err_rad):.1f} deg outside the reach of the "
            f"{robot.name} arm from its base at {base} m")


def track_path(scene: Scene, T_world_obj: np.ndarray, q_start: np.ndarray, rng: np.random.Generator,
               max_step_rad: float = 0.35) -> ReachReport:
    """IK along object poses, each seeded from the previous solution; a pose whose seeded solution
    jumps more than ``max_step_rad`` on some joint, or fails, is retried with restarts and the closest
    solution kept. Arm collisions (robot vs scene, self) are counted, object contacts are not."""
    task, robot = scene.task, scene.robot
    n = len(T_world_obj)
    qs = np.full((n, robot.kin.dof), np.nan)
    ok = np.zeros(n, dtype=bool)
    q_prev = np.asarray(q_start, dtype=float)
    steps = np.zeros(n)
    cont = robot.limits.continuous
    arm_only = PyBulletArmChecker(robot, scene.env, None, None, scene.penetration_tol_m, names=scene.names)
    collisions = 0
    for i in range(n):
        T_tool = task.tool_pose_for_object(T_world_obj[i])
        r = robot.ik(T_tool, rng, q_seed=q_prev, cfg=IKConfig(max_restarts=0, max_iters=60, null_gain=0.05))
        best = r.q if r.success else None
        if best is None or joint_distance(q_prev, best, cont) > max_step_rad:
            cands = [best] if best is not None else []
            for _ in range(8):
                rr = robot.ik(T_tool, rng, cfg=IKConfig(max_restarts=3))
                if rr.success:
                    cands.append(rr.q)
            if cands:
                best = min(cands, key=lambda q: joint_distance(q_prev, q, cont))
        if best is not None:
            steps[i] = joint_distance(q_prev, best, cont)
            qs[i] = best
            ok[i] = steps[i] <= max_step_rad
            q_prev = best
            if arm_only.in_collision(best):
                collisions += 1
    worst = int(np.argmax(np.where(ok, steps, np.inf)))
    return ReachReport(qs=qs, ok=ok, max_step_rad=float(np.max(steps)), worst_index=worst, arm_collisions=collisions)


def track_path_from_any(scene: Scene, T_world_obj: np.ndarray, starts: list[np.ndarray], rng: np.random.Generator,
                        max_step_rad: float = 0.35) -> ReachReport:
    """:func:`track_path` from each start configuration in turn (most comfortable first); the first
    report without a failed or jumping pose is returned, else the one with the fewest bad poses."""
    best = None
    for q0 in starts:
        rep = track_path(scene, T_world_obj, q0, rng, max_step_rad)
        if rep.all_ok:
            return rep
        if best is None or np.sum(~rep.ok) < np.sum(~best.ok):
            best = rep
    if best is None:
        raise ValueError("track_path_from_any: no start configuration given")
    return best
