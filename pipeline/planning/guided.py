"""CBiRRT guided by the learned TSR chain (Li & Berenson 2016, Section 4.4 used by the planner).

The chain's legs (:mod:`pipeline.planning.chain`) are planned in order; a leg ends at a configuration in the
next segment's TSR, sampled like a goal: an object pose in the next TSR, preferably in the overlap of the
two, IK'd from a node of the tree, projected onto the leg's constraints. Where the chain hands over to or from
a free segment, the target samples in the bounded TSR must also be clear of the scene (by
``exit_clearance_m``): a free-space planner cannot start from, or aim at, a nut still on its stud.
The last stage ends at the task's goal configurations, and new goal configurations keep being sampled.
"""
from __future__ import annotations

import logging
import time

import numpy as np

from pipeline.planning.baselines import bridge_sampler
from pipeline.planning.chain import ChainLeg, chain_legs, dilated
from pipeline.planning.cbirrt import CBiRRTConfig, PlanResult, PlanStatus, connect_trees, uniform_sampler
from pipeline.planning.edges import EdgeChecker, PlanStats
from pipeline.planning.problem import PlanningProblem, object_pose, unwrap_path
from pipeline.planning.projection import project
from pipeline.planning.shortcut import shortcut
from pipeline.planning.task_space import _local_rotation, connect_trees_ts

__all__ = ["guided_cbirrt"]

log = logging.getLogger(__name__)


def _region_sampler(problem: PlanningProblem, edges: EdgeChecker, target, prefer, cons: tuple, cfg: CBiRRTConfig,
                    check: bool = True, min_clearance_m: float = 0.0, toward_goal: bool = False,
                    demo_poses: np.ndarray | None = None, exit_margin: bool = False, target_cons: tuple = ()):
    """Configurations whose object pose is in ``target`` (preferably also in ``prefer``): an object pose
    sampled there, its rotation brought near a reference (the goal's with ``toward_goal``, else the seed
    node's) where the region allows, so that the free rotations of a TSR (a nut's spin) do not make the
    object turn inside a passage; IK from a random node of the tree, projected onto ``cons``,
    collision-checked. ``target_cons``: constraints the samples keep beyond ``cons`` (the pose constraint
    where a free leg enters a passage under the ``passage`` scope)."""
    T_obj_tool = np.linalg.inv(problem.T_tool_object)
    tol = problem.constraint_tol
    T_goal = object_pose(problem, problem.q_goals[0]) if problem.q_goals else None

    def inside(T):
        return target.contains(T, tol) and (prefer is None or prefer.contains(T, tol))

    def sample(rng, tree):
        seed = tree.Q[int(rng.integers(len(tree)))] if len(tree) else None
        T, from_demo = None, False
        if demo_poses is not None and len(demo_poses) and rng.random() < cfg.demo_target_prob:
            # near a demonstrated pose of the next segment: where the demonstration entered it
            Tc = demo_poses[int(rng.integers(len(demo_poses)))].copy()
            Tc[:3, 3] += rng.normal(0.0, 0.1 * problem.clearance_m, 3)
            if inside(Tc):
                T, from_demo = Tc, True
        for _ in range(30 if T is None else 0):
            Tc = prefer.sample(rng) if (prefer is not None and rng.random() < 0.5) else target.sample(rng)
            if inside(Tc):
                T = Tc
                break
        if T is None:
            T = target.sample(rng)
        ref = T_goal if (toward_goal and T_goal is not None) else (object_pose(problem, seed) if seed is not None else None)
        if ref is not None:
            # the reference's rotation itself first (a nut already turned as it will sit on its stud: it
            # cannot be spun inside the passage by a side grasp), else as close to it as the region allows
            for lim in (0.0, cfg.ts_max_rot_rad):
                T_loc = _local_rotation(ref, T, lim)
                if inside(T_loc):
                    T = T_loc
                    break
        with edges.stats.timed("ik"):
            q = problem.ik(T @ T_obj_tool, rng, seed)
        if q is None:
            return None
        with edges.stats.timed("projection"):  # well inside the target too: the next stage projects onto it
            q = project(problem, q, tuple(cons) + tuple(target_cons) + (target,), cfg.projection)
        if q is None:
            return None
        T_q = object_pose(problem, q)
        if not target.contains(T_q, tol) or not all(c.contains(T_q, tol) for c in target_cons):
            return None
        # a demonstrated pose needs no margin (the demonstration went there), other samples keep one
        return _clear_enough(edges, q, check, 0.0 if (from_demo and not exit_margin) else min_clearance_m)

    return sample


def _clear_enough(edges: EdgeChecker, q: np.ndarray, check: bool, need_m: float):
    """``q`` when collision-free (if ``check``) and at least ``need_m`` from the scene, else None."""
    if check and edges.in_collision(q):
        return None
    if need_m > 0 and edges.clearance(q, need_m) < need_m:
        edges.stats.counts["target_too_close"] += 1
        return None
    return q


def guided_cbirrt(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig = CBiRRTConfig(),
                  use_pose: bool = True, use_guiding: bool = True, sampler: str = "uniform") -> PlanResult:
    """CBiRRT through the chain of guiding TSRs (``use_guiding``) under the pose constraint (``use_pose``);
    ``sampler`` is "uniform" or "bridge". Each stage's path is shortcut under that stage's constraints."""
    t0 = time.perf_counter()
    deadline = t0 + cfg.timeout_s
    stats = PlanStats()
    edges = EdgeChecker(problem, coarse_m=cfg.coarse_m, stats=stats)
    pose = tuple(problem.constraints) if use_pose else ()
    outside = problem.outside_constraints if use_pose else None
    guiding = [None if t is None else dilated(t, cfg.guiding_margin_m) for t in problem.guiding] if use_guiding else ()
    stages = chain_legs(guiding, pose, exit_margin_m=2 * cfg.exit_clearance_m, outside=outside)
    base = bridge_sampler(problem, edges, cfg) if sampler == "bridge" else uniform_sampler(problem)
    budget = cfg.restart_after_s if (cfg.restart_after_s and len(stages) > 1) else None
    attempts = 0
    while True:
        attempts += 1
        stop = deadline if budget is None else min(deadline, time.perf_counter() + budget)
        res, may_retry = _chain_attempt(problem, rng, cfg, stages, edges, base, stats, t0, stop)
        if res.status is PlanStatus.SUCCESS or not may_retry or budget is None or time.perf_counter() >= deadline - 1e-3:
            res.stats["attempts"] = attempts
            return res
        log.info("%s: no path after a %.0f s attempt (%s); starting over with twice the budget",
                 problem.name, budget, res.reason)
        budget *= 2


def _final_stage_goals(problem: PlanningProblem, edges: EdgeChecker, stage, cfg: CBiRRTConfig,
                       q_from: np.ndarray, rng: np.random.Generator):
    """The last stage's constraints, goal configurations and goal sampler, or a reason why no path can
    reach the goal: (cons, goals, sampler, reason)."""
    tol = problem.constraint_tol
    cons, pose = stage.cons, stage.pose
    if pose and problem.q_goals:
        d = max(c.distance(object_pose(problem, problem.q_goals[0])) for c in pose)
        if d > tol:
            return cons, [], None, (f"the task's goal pose violates the learned pose constraint by {d:.3f} (m + rad): "
                                    f"no path can keep the constraint to the goal; give the goal the orientation "
                                    f"freedom the demo showed")
    goals = [g for g in problem.q_goals if all(c.distance(object_pose(problem, g)) <= tol for c in cons)]
    if not goals and len(cons) > len(pose):
        log.warning("%s: no goal configuration lies in the last guiding TSR; the last stage keeps only the "
                    "pose constraint", problem.name)
        cons = pose
        goals = [g for g in problem.q_goals if all(c.distance(object_pose(problem, g)) <= tol for c in cons)]
    goal_sampler = _final_goal_sampler(problem, edges, cons, cfg) if problem.sample_goal else None
    if stage.region is not None and cfg.task_space_in_tsr:
        # a passage leads to the goal: the goal tree must hold the arm's posture of the stage's start (the
        # same branch of its self-motion), or the trees meet in pose and cannot join without a null-space
        # swing of the arm with the object in the passage
        g = _goal_like(problem, edges, cons, q_from, rng)
        if g is not None:
            goals = [g] + goals
    if not goals and goal_sampler is None:
        return cons, goals, None, f"{stage.name}: no goal configuration satisfies the constraints"
    return cons, goals, goal_sampler, ""


def _stage_demo_poses(problem: PlanningProblem, stage, cfg: CBiRRTConfig):
    """The segment's demonstrated poses with the end of the one before (the aligned approach to a passage)
    and the start of the next, as task-space sampling targets; None when not used."""
    if not (cfg.demo_sample_prob > 0 and problem.guiding_poses):
        return None
    gp, k = problem.guiding_poses, stage.segment
    parts = [gp[k]]
    if k > 0 and len(gp[k - 1]):
        parts.insert(0, gp[k - 1][-max(1, len(gp[k - 1]) // 3):])
    if stage.target is not None and k + 1 < len(gp) and len(gp[k + 1]):
        parts.append(gp[k + 1][:max(1, len(gp[k + 1]) // 3)])
    return np.concatenate(parts)


def _chain_attempt(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig, stages,
                   edges: EdgeChecker, base, stats: PlanStats, t0: float, deadline: float):
    """One pass through the chain from the start; returns (result, whether a new attempt may succeed)."""
    full: list = []
    edge_cons: list = []
    stage_info = []
    current = [np.asarray(problem.q_start, dtype=float)]
    for si, stage in enumerate(stages):
        last = si == len(stages) - 1
        if last:
            cons, goals, goal_sampler, why = _final_stage_goals(problem, edges, stage, cfg, current[0], rng)
            if why:
                return _fail(t0, stats, stage_info, why), False
        else:
            cons, goals = stage.cons, []
            if problem.ik is None:
                raise ValueError("guided planning needs problem.ik to sample the next guiding TSR")
            goal_sampler = _region_sampler(problem, edges, stage.target, stage.prefer, cons, cfg,
                                           min_clearance_m=cfg.exit_clearance_m if stage.exit_clearance
                                           else cfg.target_clearance_frac * problem.clearance_m,
                                           toward_goal=stage.toward_goal,
                                           demo_poses=_entry_poses(problem, stage), exit_margin=stage.exit_clearance,
                                           target_cons=stage.target_cons)
        ts = time.perf_counter()
        in_ts = stage.region is not None and cons is not stage.pose and cfg.task_space_in_tsr
        if in_ts:
            R_pref = None
            if stage.toward_goal and problem.q_goals:
                R_pref = object_pose(problem, problem.q_goals[0])[:3, :3]
            path, info = connect_trees_ts(problem, edges, current, goals, cons, stage.region, cfg, rng, deadline,
                                          goal_sampler, demo_poses=_stage_demo_poses(problem, stage, cfg),
                                          R_pref=R_pref)
        else:
            path, info = connect_trees(problem, edges, current, goals, cons, cfg, rng, deadline, base, goal_sampler)
        info = {"stage": stage.name, **info, "time_s": round(time.perf_counter() - ts, 3)}
        stage_info.append(info)
        if path is None:
            where = "the goal" if last else f"segment {stage.segment + 1}'s guiding TSR"
            src = stage.name if len(stages) > 1 else "the start"  # a lone stage has no segments to name
            return _fail(t0, stats, stage_info, f"no path from {src} into {where} within the time limit "
                                                f"({cfg.timeout_s:.0f} s, {info['iterations']} iterations)"), True
        n0 = len(path)
        path = shortcut(problem, edges, path, cons, cfg, rng, deadline, task_space=in_ts)
        info["waypoints"] = [n0, len(path)]
        if full:  # the stage starts where the last ended, up to whole turns of a continuous joint
            path = list(unwrap_path(problem.robot, [full[-1]] + list(path[1:])))
            full.extend(path[1:])
        else:
            full.extend(path)
        edge_cons.extend([cons] * (len(path) - 1))
        current = [path[-1]]
    st = {"stages": stage_info, "iterations": sum(s["iterations"] for s in stage_info), **stats.to_dict()}
    return PlanResult(PlanStatus.SUCCESS, np.array(full), time.perf_counter() - t0, st,
                      edge_constraints=tuple(edge_cons)), False


def _entry_poses(problem: PlanningProblem, stage: ChainLeg, share: float = 0.3):
    """The first ``share`` of the next segment's demonstrated poses (world frame), or None."""
    k = stage.segment + 1
    if not problem.guiding_poses or k >= len(problem.guiding_poses) or stage.target is None:
        return None
    P = problem.guiding_poses[k]
    return P[:max(1, int(np.ceil(share * len(P))))] if len(P) else None


def _seeded_goal(problem: PlanningProblem, edges: EdgeChecker, cons: tuple, T_goal_tool: np.ndarray,
                 q_seed: np.ndarray, rng: np.random.Generator):
    """IK of the goal tool pose seeded at ``q_seed`` (damped least squares from there keeps its posture),
    when collision-free and within ``cons``; else None."""
    with edges.stats.timed("ik"):
        q = problem.ik(T_goal_tool, rng, q_seed)
    if q is None or edges.in_collision(q):
        return None
    tol = problem.constraint_tol
    return q if all(c.distance(object_pose(problem, q)) <= tol for c in cons) else None


def _goal_like(problem: PlanningProblem, edges: EdgeChecker, cons: tuple, q_ref: np.ndarray,
               rng: np.random.Generator):
    """A goal configuration in the posture of ``q_ref`` (:func:`_seeded_goal`), or None."""
    if problem.ik is None or not problem.q_goals:
        return None
    q = _seeded_goal(problem, edges, cons, problem.robot.fk(problem.q_goals[0]), q_ref, rng)
    if q is not None:
        edges.stats.counts["goal_like_start"] += 1
    return q


def _final_goal_sampler(problem: PlanningProblem, edges: EdgeChecker, cons: tuple, cfg: CBiRRTConfig):
    """New goal configurations: IK of the goal pose seeded from a node of the start tree (the same branch
    of the arm's self-motion, so that the trees can join through the null space), or from scratch."""
    tol = problem.constraint_tol
    T_goal_tool = problem.robot.fk(problem.q_goals[0]) if problem.q_goals else None

    def sample(rng, tree):
        if T_goal_tool is not None and problem.ik is not None and len(tree) and rng.random() < 0.7:
            return _seeded_goal(problem, edges, cons, T_goal_tool, tree.Q[int(rng.integers(len(tree)))], rng)
        with edges.stats.timed("ik"):
            q = problem.sample_goal(rng)
        if q is None or not all(c.distance(object_pose(problem, q)) <= tol for c in cons):
            return None
        return q

    return sample


def _fail(t0, stats, stage_info, reason) -> PlanResult:
    st = {"stages": stage_info, "iterations": sum(s["iterations"] for s in stage_info), **stats.to_dict()}
    return PlanResult(PlanStatus.FAILURE, None, time.perf_counter() - t0, st, reason)
