"""CBiRRT guided by the learned TSR chain (Li & Berenson 2016, Section 4.4 used by the planner), the
bridge-test sampler of the paper's planner 2, and shortcutting that keeps every constraint.

The chain. The guiding TSRs are ordered along the demonstration; segment i's TSR holds from the moment the
object enters it until a configuration in segment i+1's TSR is reached (sampled like a goal: an object
pose in the next TSR, preferably in the overlap of the two, IK'd from a node of the tree, projected onto
the stage's constraints). While crossing from TSR i to TSR i+1 the active constraint is their union, so
the path never leaves the demonstrated corridor, even when the two boxes (each in its own RVD frame)
barely overlap. A free segment (None) constrains nothing but the pose constraint. Where the chain hands over to or from
a free segment, the target samples in the bounded TSR must also be clear of the scene (by
``exit_clearance_m``): a free-space planner cannot start from, or aim at, a nut still on its stud.
The last stage ends at the task's goal configurations, and new goal configurations keep being sampled.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from ..tsr import TSR, TSRSet
from .cbirrt import CBiRRTConfig, PlanResult, PlanStatus, Tree, connect_trees, constrained_extend, uniform_sampler
from .edges import EdgeChecker, PlanStats
from .problem import PlanningProblem, object_pose, unwrap_path
from .projection import project
from .task_space import PoseTree, _local_rotation, connect_trees_ts, ts_extend

__all__ = ["Stage", "chain_stages", "dilated", "guided_cbirrt", "shortcut", "bridge_sampler", "path_length"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Stage:
    """One leg of the chain: plan under ``cons`` until a configuration whose object pose is in ``target``
    (None: the task's goal configurations); ``prefer`` is the region the target samples should also be in
    (the overlap with the current segment's TSR). ``segment`` indexes the guiding TSRs."""

    segment: int
    cons: tuple
    target: object | None = None
    prefer: object | None = None
    region: object | None = None  # the guiding region of this stage (a TSR or a union), None when free
    exit_clearance: bool = False  # target samples must be clear of the scene (the hand-over to/from a free segment)
    toward_goal: bool = False  # target rotations near the goal's (no free segment left to turn the object in)

    @property
    def name(self) -> str:
        return f"segment {self.segment}" + ("" if self.target is None else f" -> {self.segment + 1}")


def dilated(t: TSR, margin_m: float) -> TSR:
    """``t`` with its translation bounds widened by ``margin_m`` on every side (rotation bounds kept)."""
    if margin_m <= 0:
        return t
    B = np.array(t.Bw, dtype=float)
    B[:3, 0] -= margin_m
    B[:3, 1] += margin_m
    return TSR(t.T0_w, t.Tw_e, B)


def chain_stages(guiding, pose: tuple, exit_margin_m: float = 0.0) -> list[Stage]:
    """The stages of the chain for the ordered guiding TSRs (world frame, None = free) and the pose
    constraints ``pose`` that hold everywhere. Where a bounded segment hands over to a free one, its TSR is
    widened by ``exit_margin_m`` for that stage: the segment's box ends where the demonstration's feasible
    ratio changed, which can be a millimetre past the end of the passage, too close to the scene for the
    hand-over's clearance (remove_nut learned with seed 3: no target clear by 3 mm in 180 s)."""
    g = list(guiding)
    if not g:
        return [Stage(0, tuple(pose))]
    out = []
    for i, t in enumerate(g):
        tg = all(x is not None for x in g[i + 1:])
        if i == len(g) - 1:
            out.append(Stage(i, tuple(pose) + ((t,) if t is not None else ()), region=t, toward_goal=True))
        elif t is None and g[i + 1] is None:
            continue
        elif t is None:
            out.append(Stage(i, tuple(pose), target=g[i + 1], exit_clearance=True, toward_goal=tg))
        elif g[i + 1] is None:
            # leave TSR i where the object is clear of the scene: the free segment's planner starts there
            tx = dilated(t, exit_margin_m)
            out.append(Stage(i, tuple(pose) + (tx,), target=tx, region=tx, exit_clearance=True))
        else:
            u = TSRSet((t, g[i + 1]))
            out.append(Stage(i, tuple(pose) + (u,), target=g[i + 1], prefer=t, region=u, toward_goal=tg))
    return out


def path_length(path) -> float:
    P = np.asarray(path)
    return float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))) if len(P) > 1 else 0.0


def shortcut(problem: PlanningProblem, edges: EdgeChecker, path: list, cons: tuple, cfg: CBiRRTConfig,
             rng: np.random.Generator, deadline: float, task_space: bool = False) -> list:
    """Random shortcuts that keep the constraints: the constrained extension (projection and edge checks;
    in the task space with ``task_space``, as the stage was planned) is re-run from path[i] toward
    path[j]; the detour is replaced when the extension reaches path[j] exactly and is shorter in joint
    space."""
    path = list(path)
    for it in range(cfg.shortcut_iters):
        if len(path) < 3 or time.perf_counter() > deadline:
            break
        if it == 0 and cfg.shortcut_whole_first:  # a free stage's whole detour often goes in one piece
            i, j = 0, len(path) - 1
        else:
            i, j = sorted(rng.choice(len(path), 2, replace=False).tolist())
        if j - i < 2:
            continue
        # any replacement is at least as long as the straight joint-space line, so a detour within
        # ``cfg.shortcut_min_gain`` of it cannot shrink enough to pay for the (costly, in a passage) re-run
        old_len = path_length(path[i:j + 1])
        if old_len - float(np.linalg.norm(np.asarray(path[j]) - np.asarray(path[i]))) <= cfg.shortcut_min_gain * old_len:
            edges.stats.counts["shortcut_skipped"] += 1
            continue
        with edges.stats.timed("shortcut"):
            new = _shortcut_detour(problem, edges, path[i], path[j], old_len, cons, cfg, task_space)
        if new is not None:
            path = path[:i] + new + path[j + 1:]
    return path


class _EdgeLog:
    """Stands in for the edge checker during a shortcut's extension: every edge is taken as free and kept,
    to be checked once the detour is known to be shorter (:func:`_shortcut_detour`)."""

    def __init__(self, edges: EdgeChecker):
        self.stats = edges.stats
        self.edges: list = []

    def free(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        self.edges.append((q0, q1))
        return True


def _extend_to(problem: PlanningProblem, edges, q_from, q_to, cons: tuple, cfg: CBiRRTConfig, task_space: bool):
    """The constrained extension (in the task space with ``task_space``) from q_from toward q_to: (detour or
    None when it does not reach q_to exactly)."""
    if task_space:
        tree = PoseTree(problem, [q_from])
        k, reached = ts_extend(problem, edges, tree, 0, object_pose(problem, q_to), q_to, cons, cfg, connect=True)
    else:
        tree = Tree([q_from])
        k, reached = constrained_extend(problem, edges, tree, 0, q_to, cons, cfg, connect=True)
    if not reached:
        return None
    new = tree.path_to(k)
    return new if np.array_equal(new[-1], q_to) else None


def _shortcut_detour(problem: PlanningProblem, edges: EdgeChecker, q_from, q_to, old_len: float, cons: tuple,
                     cfg: CBiRRTConfig, task_space: bool):
    """The detour from q_from to q_to that replaces a stretch of length ``old_len``, or None.

    The extension's steps depend on its projections, not on its edge checks (an edge in collision only ends
    it), so it runs first with every edge taken as free, and the edges are checked, in order, only for a
    detour that reaches q_to and is shorter (a third of the detours that reach are not). An edge in
    collision before the last one is where the checked extension would have stopped: no detour. At the
    last one the checked extension might have gone on (the task-space extension's null-space join tries
    again), so it is run as before. Same detours as checking every edge on the way."""
    log = _EdgeLog(edges)
    new = _extend_to(problem, log, q_from, q_to, cons, cfg, task_space)
    if new is None or path_length(new) >= old_len - 1e-9:
        return None
    for n, (q0, q1) in enumerate(log.edges):
        if not edges.free(q0, q1):
            if n < len(log.edges) - 1:
                return None
            new = _extend_to(problem, edges, q_from, q_to, cons, cfg, task_space)
            return new if new is not None and path_length(new) < old_len - 1e-9 else None
    return new


def bridge_sampler(problem: PlanningProblem, edges: EdgeChecker, cfg: CBiRRTConfig, uniform_share: float = 0.5,
                   tries: int = 10):
    """Hsu et al. 2003's bridge test mixed with uniform samples: q1 in collision, q2 ~ N(q1, sigma) in
    collision, their midpoint free -> a sample in a narrow passage."""
    lo, hi = problem.robot.lower, problem.robot.upper

    def sample(rng, tree):
        if rng.random() < uniform_share:
            return rng.uniform(lo, hi)
        for _ in range(tries):
            q1 = rng.uniform(lo, hi)
            if not edges.in_collision(q1):
                continue
            q2 = np.clip(q1 + rng.normal(0.0, cfg.bridge_sigma_rad, len(q1)), lo, hi)
            if not edges.in_collision(q2):
                continue
            qm = (q1 + q2) / 2
            if not edges.in_collision(qm):
                edges.stats.counts["bridge_samples"] += 1
                return qm
        return None

    return sample


def _region_sampler(problem: PlanningProblem, edges: EdgeChecker, target, prefer, cons: tuple, cfg: CBiRRTConfig,
                    check: bool = True, min_clearance_m: float = 0.0, toward_goal: bool = False,
                    demo_poses: np.ndarray | None = None, exit_margin: bool = False):
    """Configurations whose object pose is in ``target`` (preferably also in ``prefer``): an object pose
    sampled there, its rotation brought near a reference (the goal's with ``toward_goal``, else the seed
    node's) where the region allows, so that the free rotations of a TSR (a nut's spin) do not make the
    object turn inside a passage; IK from a random node of the tree, projected onto ``cons``,
    collision-checked."""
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
            q = project(problem, q, tuple(cons) + (target,), cfg.projection)
        if q is None:
            return None
        if not target.contains(object_pose(problem, q), tol):
            return None
        if check and edges.in_collision(q):
            return None
        # a demonstrated pose needs no margin (the demonstration went there), other samples keep one
        need = 0.0 if (from_demo and not exit_margin) else min_clearance_m
        if need > 0 and edges.clearance(q, need) < need:
            edges.stats.counts["target_too_close"] += 1
            return None
        return q

    return sample


def guided_cbirrt(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig = CBiRRTConfig(),
                  use_pose: bool = True, use_guiding: bool = True, sampler: str = "uniform") -> PlanResult:
    """CBiRRT through the chain of guiding TSRs (``use_guiding``) under the pose constraint (``use_pose``);
    ``sampler`` is "uniform" or "bridge". Each stage's path is shortcut under that stage's constraints."""
    t0 = time.perf_counter()
    deadline = t0 + cfg.timeout_s
    stats = PlanStats()
    edges = EdgeChecker(problem, coarse_m=cfg.coarse_m, stats=stats)
    pose = tuple(problem.constraints) if use_pose else ()
    guiding = [None if t is None else dilated(t, cfg.guiding_margin_m) for t in problem.guiding] if use_guiding else ()
    stages = chain_stages(guiding, pose, exit_margin_m=2 * cfg.exit_clearance_m)
    base = bridge_sampler(problem, edges, cfg) if sampler == "bridge" else uniform_sampler(problem)
    budget = cfg.restart_after_s if (cfg.restart_after_s and len(stages) > 1) else None
    attempts = 0
    while True:
        attempts += 1
        stop = deadline if budget is None else min(deadline, time.perf_counter() + budget)
        res, may_retry = _chain_attempt(problem, rng, cfg, stages, pose, edges, base, stats, t0, stop)
        if res.status is PlanStatus.SUCCESS or not may_retry or budget is None or time.perf_counter() >= deadline - 1e-3:
            res.stats["attempts"] = attempts
            return res
        log.info("%s: no path after a %.0f s attempt (%s); starting over with twice the budget",
                 problem.name, budget, res.reason)
        budget *= 2


def _final_stage_goals(problem: PlanningProblem, edges: EdgeChecker, stage, pose: tuple, cfg: CBiRRTConfig,
                       q_from: np.ndarray, rng: np.random.Generator):
    """The last stage's constraints, goal configurations and goal sampler, or a reason why no path can
    reach the goal: (cons, goals, sampler, reason)."""
    tol = problem.constraint_tol
    cons = stage.cons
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


def _chain_attempt(problem: PlanningProblem, rng: np.random.Generator, cfg: CBiRRTConfig, stages, pose: tuple,
                   edges: EdgeChecker, base, stats: PlanStats, t0: float, deadline: float):
    """One pass through the chain from the start; returns (result, whether a new attempt may succeed)."""
    full: list = []
    edge_cons: list = []
    stage_info = []
    current = [np.asarray(problem.q_start, dtype=float)]
    for si, stage in enumerate(stages):
        last = si == len(stages) - 1
        if last:
            cons, goals, goal_sampler, why = _final_stage_goals(problem, edges, stage, pose, cfg, current[0], rng)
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
                                           demo_poses=_entry_poses(problem, stage), exit_margin=stage.exit_clearance)
        ts = time.perf_counter()
        in_ts = stage.region is not None and cons is not pose and cfg.task_space_in_tsr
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


def _entry_poses(problem: PlanningProblem, stage: Stage, share: float = 0.3):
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
