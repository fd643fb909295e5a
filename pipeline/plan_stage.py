"""The plan stage: a task, its scene and its learned constraints become a :class:`PlanningProblem`, which
the planners of :mod:`pipeline.planning` solve (or the Section 6 race, here because it starts its entrants
on the task). The run (:mod:`pipeline.run`), ``scripts/plan.py`` and the benchmarks plan through :func:`plan_task`.
"""
from __future__ import annotations

import dataclasses
import logging
import queue
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pipeline.core.bullet import pb
from mocap_io.atomic import atomic_write_json, atomic_write_npz
from mocap_io.transforms import inv_pose, wrap_near, wrap_to_pi
from robots.kinematics import IKConfig
from tasks import build_scene
from tasks.reach import require_grasp_outside, start_goal_configurations, why_unreachable
from tasks.clearance import MIN_CLEARANCE_M, settle_free, tightest_clearance
from tasks.scene import object_radius
from pipeline.core.pose_scope import PoseScope, as_pose_scope, tilt_tsr
from pipeline.core.processes import helper_context
from pipeline.core.errors import PipelineError, PlanningError
from pipeline.learning.learn import LearnedConstraints
from pipeline.planning import CBiRRTConfig, PlanningProblem, PlanResult, PlanStatus
from pipeline.planning.api import Method, as_method, is_applicable, not_applicable, plan, uses_pose_constraint, validated

__all__ = ["TaskPlan", "problem_for_task", "orientation_constraints", "nearest_chain", "END_WEIGHTS", "tilt_requirement", "plan_task", "race", "RACE_ENTRANTS",
           "plan_summary", "write_plan"]

log = logging.getLogger(__name__)

#: the race's entrants: the paper's method; the guiding constraints without the pose constraint (planner 3:
#: fast where only the pose constraint is spurious, a wheel set down turned); and the conventional planner
#: (planner 1), probabilistically complete where the learned constraints are wrong altogether
RACE_ENTRANTS = (Method.CBIRRT_GUIDING_POSE, Method.CBIRRT_GUIDING, Method.CBIRRT)


@dataclass(frozen=True)
class TaskPlan:
    """What the plan stage returns: the planner's result, the problem it solved and the scene it was built
    on (usable while the scene's PyBullet client stays connected), and the time taken to set it up."""

    result: PlanResult
    problem: PlanningProblem
    scene: object
    setup_s: float


def tilt_requirement(limit_deg: float):
    """``requirement(T_world_object)``: the object's z axis within ``limit_deg`` of the world's (the cup
    stays upright)."""
    c = float(np.cos(np.radians(limit_deg)))
    return lambda T: float(T[2, 2]) >= c


def settled_task(task, scene):
    """``task`` with a start or goal in slight contact with the scene (a demonstration's first or last pose,
    the object resting in its passage) moved just out of it; one deeper in is refused with the depth."""
    changes = {}
    for what in ("start", "goal"):
        T_ref = task.T_ref_start if what == "start" else task.T_ref_goal
        T_world = task.T_world_ref @ T_ref
        T_new, moved, left = settle_free(scene, T_world)
        if left > 0:
            raise PlanningError(f"{task.name}: the object at its {what} pose is {left * 1000:.2f} mm inside the "
                                f"scene ({scene.names.get(scene.reference, 'reference')} or an obstacle): give a "
                                f"free [{what}] in the task file")
        if moved > 0:
            log.info("%s: the %s pose touched the scene; moved %.2f mm out of it", task.name, what, moved * 1000)
            changes[f"T_ref_{what}"] = inv_pose(task.T_world_ref) @ T_new
    if not changes:
        return task
    out = dataclasses.replace(task, **changes)
    scene.task = out
    return out


def _start_and_goals(task, scene, rng: np.random.Generator, n_goals: int, q_start, q_goals):
    if q_start is not None and q_goals is not None:
        return q_start, q_goals
    sg = start_goal_configurations(scene, rng, n_solutions=max(1, n_goals))
    if not sg["start"]:
        raise PlanningError(f"{task.name}: no collision-free arm configuration holds the object at its start pose: "
                            + why_unreachable(scene, task.T_world_start, rng))
    if not sg["goal"]:
        raise PlanningError(f"{task.name}: no collision-free arm configuration holds the object at its goal pose: "
                            + why_unreachable(scene, task.T_world_goal, rng))
    q0 = sg["start"][0] if q_start is None else q_start
    require_grasp_outside(scene, q0)  # the holding fingers are left out of every other check
    return q0, (sg["goal"] if q_goals is None else q_goals)


def _ik_functions(task, robot, checker):
    """``ik(T_world_tool, rng, q_seed)`` for the planners (seeded solutions keep continuous joints within pi
    of the seed) and ``sample_goal(rng)`` (a new collision-free goal configuration, or None)."""
    ik_cfg = IKConfig(max_restarts=1, max_iters=60)
    cont = robot.limits.continuous

    def unwrap(q, ref):
        """Continuous joints moved by whole turns to lie within pi of ``ref`` (IK returns them in [-pi, pi])."""
        q = np.array(q, dtype=float)
        q[cont] = wrap_near(q[cont], ref[cont])
        return q

    def ik(T_world_tool, rng_, q_seed=None):
        seed = None if q_seed is None else np.where(cont, wrap_to_pi(np.asarray(q_seed)), q_seed)
        r = robot.ik(T_world_tool, rng_, q_seed=seed, cfg=ik_cfg)
        if not r.success:
            return None
        return r.q if q_seed is None else unwrap(r.q, np.asarray(q_seed, dtype=float))

    T_goal_tool = task.tool_pose_for_object(task.T_world_goal)

    def sample_goal(rng_):
        r = robot.ik(T_goal_tool, rng_, cfg=IKConfig(max_restarts=3))
        if not r.success or checker.in_collision(r.q):
            return None
        return r.q

    return ik, sample_goal


def problem_for_task(task, scene, learned: LearnedConstraints | None, rng: np.random.Generator,
                     n_goals: int = 3, q_start: np.ndarray | None = None, q_goals=None,
                     refuse_pose_violation: bool = True, pose_scope: PoseScope | str | None = None) -> PlanningProblem:
    """Start configuration (the most comfortable collision-free IK solution of the start pose), several
    goal configurations, the world-frame pose constraint and guiding TSRs (placed through the task's
    reference frame), IK and goal sampling for the planners, and the task's hard requirement. ``scene``
    must have been built ``with_robot=True``. ``q_start``/``q_goals`` override the IK (e.g. to give
    parallel planners the same problem). A start or goal outside the pose constraint raises, or with
    ``refuse_pose_violation=False`` is kept in ``pose_violation`` for the planners that do not keep it.
    ``pose_scope`` (default: the task file's): where the pose constraint holds (pipeline.core.pose_scope)."""
    robot, checker = scene.robot, scene.checker
    task = settled_task(task, scene)
    q_start, q_goals = _start_and_goals(task, scene, rng, n_goals, q_start, q_goals)
    cons, outside, guiding, demo, violation = (), None, (), (), ""
    if learned is not None:
        cons, outside = orientation_constraints(task, learned, pose_scope)
        chain = nearest_chain(task, learned)
        guiding, violation = _reach_ends(task, tuple(None if t is None else t.in_frame(task.T_world_ref)
                                                     for _, t in chain.guiding_ref), cons, outside)
        if violation and refuse_pose_violation:
            raise PlanningError(violation)
        demo = tuple(np.einsum("ij,njk->nik", task.T_world_ref, chain.T_ref_obj[s:e])
                     for (s, e), _ in chain.guiding_ref)
    ik, sample_goal = _ik_functions(task, robot, checker)
    req = tilt_requirement(task.tilt_limit_deg) if task.tilt_limit_deg is not None else None
    return PlanningProblem(robot=robot.model(), checker=checker, q_start=np.asarray(q_start, dtype=float),
                           q_goals=tuple(np.asarray(g, dtype=float) for g in q_goals),
                           T_tool_object=task.T_tool_object, object_radius_m=object_radius(task),
                           clearance_m=planning_clearance_m(task, scene, learned), constraints=cons, guiding=guiding,
                           guiding_poses=demo, ik=ik, sample_goal=sample_goal, requirement=req, name=task.name,
                           pose_violation=violation, outside_constraints=outside)


#: weights of a pose's displacement from a TSR (m, m, m, rad, rad, rad): 1 mm counts as much as 1 deg / 17
END_WEIGHTS = np.r_[1.0, 1.0, 1.0, 0.05, 0.05, 0.05]


def nearest_chain(task, learned: LearnedConstraints):
    """The guiding chain (:meth:`LearnedConstraints.chains`) whose first TSR lies nearest the task's start
    and whose last lies nearest its goal (a free end is near anything), the first demonstration's on a tie.

    Why not a merge of the chains: each chain's TSRs were fitted to one demonstration's explored, connected
    samples, so each is a corridor known to be passable; a box over two demonstrations at two studs would
    span the space between them, which nobody explored. The chain whose ends hold the task's start and goal
    is the demonstration that went where the task goes, and choosing it costs no planning time."""
    best, best_cost = None, np.inf
    for c in learned.chains():
        ends = ((c.guiding_ref[0][1], task.T_world_start), (c.guiding_ref[-1][1], task.T_world_goal))
        cost = sum(0.0 if t is None else float(np.linalg.norm(END_WEIGHTS * t.in_frame(task.T_world_ref).displacement(T)))
                   for t, T in ends)
        if cost < best_cost - 1e-9:
            best, best_cost = c, cost
    if len(learned.alternatives):
        log.info("%s: planning with the guiding chain of %s (of %d demonstrations)", task.name, best.source,
                 len(learned.alternatives) + 1)
    return best


def orientation_constraints(task, learned: LearnedConstraints, pose_scope=None) -> tuple[tuple, tuple | None]:
    """The problem's ``constraints`` and ``outside_constraints`` under ``pose_scope`` (default: the task
    file's): the learned pose constraint where the scope keeps it, and the task's tilt limit
    (:func:`~pipeline.core.pose_scope.tilt_tsr`) where it does not."""
    scope = as_pose_scope(task.pose_scope if pose_scope is None else pose_scope)
    tilt = (tilt_tsr(task.tilt_limit_deg),) if task.tilt_limit_deg is not None else ()
    if scope is PoseScope.OFF:
        return tilt, None
    return (learned.pose_constraint_world,), (tilt if scope is PoseScope.PASSAGE else None)


def _reach_ends(task, guiding: tuple, cons: tuple, outside: tuple | None = None) -> tuple[tuple, str]:
    """The guiding chain with its first TSR widened to hold the task's start and its last to hold the
    goal, when they lie outside (a nut the demonstration left seated at another angle about its stud) but
    within the pose constraint; and why no path can keep the pose constraint, naming the dimension and the
    distance, when the start or the goal violates it ("" otherwise). An end in a free segment keeps
    ``outside`` instead, when given (the ``passage`` scope)."""
    ends = [(0, "start", task.T_world_start), (len(guiding) - 1, "goal", task.T_world_goal)]
    out = list(guiding)
    for k, what, T in ends:
        free_end = outside is not None and (not guiding or guiding[k] is None)
        why = _violation(task, what, T, outside if free_end else cons)
        if why:
            return guiding, why
        g = out[k] if out else None
        if g is None:
            continue
        d = g.displacement(T)
        if np.any(d):
            j = int(np.argmax(np.abs(d) * np.r_[1.0, 1.0, 1.0, 0.05, 0.05, 0.05]))
            log.info("%s: the %s lies %s (%s) outside the %s guiding TSR; the TSR is widened to hold it",
                     task.name, what, _dim_amount(j, d[j]), DIMS[j], "first" if k == 0 else "last")
            out[k] = g.extended_to(T)
    return tuple(out), ""


#: how far (m + rad) a start or goal may lie outside the pose constraint (the planner's constraint tolerance);
#: the six TSR dimensions, in the order of their bounds
POSE_TOL, DIMS = PlanningProblem.__dataclass_fields__["constraint_tol"].default, ("x", "y", "z", "roll", "pitch", "yaw")


def _violation(task, what: str, T_world_obj: np.ndarray, cons: tuple) -> str:
    """Why the object at ``what`` (the start or the goal) cannot keep ``cons``, with the options, or ""."""
    for c in cons:
        d = c.displacement(T_world_obj)
        if np.linalg.norm(d) <= POSE_TOL:
            continue
        j = int(np.argmax(np.abs(d)))
        amount = f"{_dim_amount(j, d[j])} ({DIMS[j]})"
        if _is_tilt(task, c):
            return (f"{task.name}: the {what} pose tilts the {task.moving.name} past the task's "
                    f"{task.tilt_limit_deg:g} deg limit ([task] tilt_limit_deg) by {amount}: give the {what} an "
                    "upright orientation")
        return (f"{task.name}: the {what} pose violates the learned pose constraint by {amount}: no path can keep "
                f"the constraint there. Give the {what} an orientation the demonstration held, or choose where the "
                "constraint holds: --pose-constraint passage (only in the passage) or off (nowhere), also "
                "[learning] pose_constraint in the task file; or plan with --method race (its conventional "
                "entrant does not keep it)")
    return ""


def _is_tilt(task, c) -> bool:
    """Is ``c`` the task's tilt limit (not the learned pose constraint)?"""
    return task.tilt_limit_deg is not None and np.array_equal(c.Bw, tilt_tsr(task.tilt_limit_deg).Bw)


def _dim_amount(j: int, v: float) -> str:
    return f"{abs(v) * 1000:.2f} mm" if j < 3 else f"{np.degrees(abs(v)):.2f} deg"


def planning_clearance_m(task, scene, learned: LearnedConstraints | None) -> float:
    """The tightest clearance the planner's checks resolve: the learned one (measured along the
    demonstration), and at most the gap at this task's own start and goal (a transfer task's differ)."""
    path = learned.T_ref_obj if learned is not None and learned.clearance_m is None else np.zeros((0, 4, 4))
    est = tightest_clearance(scene, path, (task.T_ref_start, task.T_ref_goal))
    c = est.clearance_m if learned is None or learned.clearance_m is None else min(learned.clearance_m,
                                                                                   est.clearance_m)
    return max(c, MIN_CLEARANCE_M)


def plan_task(task, learned: LearnedConstraints | None, method: str | Method = Method.CBIRRT_GUIDING_POSE,
              cfg: CBiRRTConfig = CBiRRTConfig(), seed: int = 0, q_start=None, q_goals=None,
              client: int | None = None, scene=None, pose_scope: PoseScope | str | None = None) -> TaskPlan:
    """The plan stage. Builds the scene (in ``client``, or a new DIRECT client that is closed afterwards;
    or reuses the prebuilt ``scene`` of this task, as benchmark workers do), the problem from one
    generator seeded with ``seed``, and plans with ``method`` (the race included); the path is validated.
    The returned problem's checker is usable while the scene's client stays connected. ``pose_scope``:
    where the pose constraint holds (default: the task file's ``[learning] pose_constraint``)."""
    method = as_method(method)
    scope = as_pose_scope(task.pose_scope if pose_scope is None else pose_scope, "--pose-constraint")
    own = client is None and scene is None
    c = pb.connect(pb.DIRECT) if own else client
    try:
        t0 = time.perf_counter()
        if scene is None:
            scene = build_scene(task, c, with_robot=True)
        rng = np.random.default_rng(seed)
        prob = problem_for_task(task, scene, learned, rng, q_start=q_start, q_goals=q_goals,
                                refuse_pose_violation=method is Method.CBIRRT_GUIDING_POSE, pose_scope=scope)
        setup_s = time.perf_counter() - t0
        if method is Method.RACE:
            res = (race(task, learned, prob, rng, cfg, pose_scope=scope) if is_applicable(prob, method)
                   else not_applicable(method))
            res = validated(prob, dataclasses.replace(res, method=method))
        else:
            res = plan(prob, method, cfg, rng)
        res = dataclasses.replace(res, stats={**res.stats, "pose_scope": str(scope)})
        return TaskPlan(res, prob, scene, round(setup_s, 3))
    finally:
        if own:
            pb.disconnect(c)


def _entrant(task, learned, method: Method, cfg: CBiRRTConfig, seed: int, q_start, q_goals,
             out, pose_scope=None) -> None:
    """One entrant of the race, in its own process: plans the task and reports (method, status, path,
    time, reason, stats, which edges keep each of the problem's constraints) on ``out``."""
    try:
        tp = plan_task(task, learned, method, cfg, seed, q_start=q_start, q_goals=q_goals, pose_scope=pose_scope)
        res, cons = tp.result, tuple(tp.problem.constraints)
        kept = [[any(c is p for c in e) for p in cons] for e in (res.edge_constraints or ())]
        out.put((method, res.status, None if res.path is None else res.path.tolist(), res.time_s, res.reason,
                 res.stats, kept))
    except Exception as e:  # noqa: BLE001 - any failure of the child goes to the parent; a PipelineError as it says
        why = str(e) if isinstance(e, PipelineError) else f"{type(e).__name__}: {e}"
        out.put((method, PlanStatus.FAILURE, None, 0.0, why, {}, []))


def _first_success(procs, out, deadline: float):
    """(winner, reasons): the first success's (method, path, time, stats, kept constraints), or None; reasons."""
    reasons = {}
    while len(reasons) < len(procs) and time.perf_counter() < deadline:
        try:
            method, status, path, t, reason, stats, kept = out.get(timeout=0.5)
        except queue.Empty:
            if not any(p.is_alive() for p in procs) and out.empty():
                break
            continue
        if status == PlanStatus.SUCCESS:
            return (method, np.array(path), t, stats, kept), reasons
        reasons[method] = reason
    return None, reasons


def race(task, learned: LearnedConstraints | None, problem: PlanningProblem, rng: np.random.Generator,
         cfg: CBiRRTConfig = CBiRRTConfig(), entrants=RACE_ENTRANTS, pose_scope=None) -> PlanResult:
    """The paper's Section 6 suggestion: run the guided planner and a conventional one in parallel and keep
    the first valid path. The learned constraints may exclude every solution (a wrong demonstration); the
    conventional planner is probabilistically complete, the guided one fast: together, both.

    Each entrant runs in its own process (:func:`pipeline.core.processes.helper_context`, its own PyBullet
    client) on the task, the learned constraints and the problem's start and goal configurations; its path
    is validated in the child. An entrant that keeps the pose constraint on a problem whose start or goal
    violates it is not started: its reason is the problem's. Returns the first success, or every reason."""
    entrants = [m for m in entrants if is_applicable(problem, m)]
    t0 = time.perf_counter()
    ctx = helper_context()
    out = ctx.Queue()
    seeds = rng.integers(0, 2**31 - 1, len(entrants))
    refused = {m: problem.pose_violation for m in entrants if problem.pose_violation and uses_pose_constraint(m)}
    procs = [ctx.Process(target=_entrant, daemon=True,
                         args=(task, learned, m, cfg, int(s),
                               problem.q_start.tolist(), [g.tolist() for g in problem.q_goals], out, pose_scope))
             for m, s in zip(entrants, seeds) if m not in refused]
    for p in procs:
        p.start()
    try:  # children have their own time limit; the deadline is a safety net
        winner, reasons = _first_success(procs, out, t0 + cfg.timeout_s + 60.0)
        reasons = {**refused, **reasons}
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
    dt = time.perf_counter() - t0
    names = [str(m) for m in entrants]
    if winner is None:
        why = "; ".join(f"{m}: {r}" for m, r in reasons.items()) or "no entrant reported"
        return PlanResult(PlanStatus.FAILURE, None, dt, {"entrants": names}, f"every entrant failed ({why})")
    method, path, t, stats, kept = winner
    # the winner validated its path under its own chain in its process; the parent re-validates it under
    # the orientation constraints on the edges where the winner kept them (the same problem's, by position)
    cons = tuple(problem.constraints)
    edge_cons = tuple(tuple(c for c, k in zip(cons, ks) if k) for ks in kept)
    others = {str(m): reasons.get(m, f"stopped when {method} won") for m in entrants if m != method}
    return PlanResult(PlanStatus.SUCCESS, path, dt, {"winner": str(method), "winner_time_s": t, "entrants": names,
                                                     "others": others, "winner_stats": stats},
                      edge_constraints=edge_cons)


def plan_summary(task_name: str, res: PlanResult) -> str:
    """One line: the method, the status, and the time and validation (on success) or the reason."""
    if res.status is PlanStatus.SUCCESS:
        v = res.stats.get("validation", {})
        return (f"{task_name} {res.method}: success in {res.time_s:.2f} s, {len(res.path)} waypoints, validated "
                f"({v.get('n_checks', 0)} checks, worst constraint {v.get('worst_constraint', 0):.2e})")
    return f"{task_name} {res.method}: {res.status}: {res.reason}"


def write_plan(out_dir: Path, task, plan_: TaskPlan, seed: int, cfg: CBiRRTConfig) -> dict:
    """``path.npz`` (path (N, dof), on success) and ``plan.json``, written atomically."""
    out_dir = Path(out_dir)
    res, prob = plan_.result, plan_.problem
    report = {"task": task.name, "method": res.method, "seed": seed, "status": res.status, "reason": res.reason,
              "time_s": round(res.time_s, 3), "config": asdict(cfg), "stats": res.stats,
              "setup_s": plan_.setup_s, "q_start": prob.q_start.tolist(),
              "q_goals": [g.tolist() for g in prob.q_goals], "clearance_m": prob.clearance_m}
    if res.path is not None:
        atomic_write_npz(out_dir / "path.npz", path=res.path, validated=res.status is PlanStatus.SUCCESS)
        report["path_file"] = "path.npz"
        report["n_waypoints"] = len(res.path)
    atomic_write_json(out_dir / "plan.json", report)
    return report
