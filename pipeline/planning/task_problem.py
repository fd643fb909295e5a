"""Build a :class:`PlanningProblem` for a task, its scene and its learned constraints."""
from __future__ import annotations

import numpy as np

from ..errors import PlanningError
from ..exploration import object_radius
from ..learning import LearnedConstraints
from .problem import PlanningProblem

__all__ = ["problem_for_task", "tilt_requirement"]


def tilt_requirement(limit_deg: float):
    """``requirement(T_world_object)``: the object's z axis within ``limit_deg`` of the world's (the cup
    stays upright)."""
    c = float(np.cos(np.radians(limit_deg)))
    return lambda T: float(T[2, 2]) >= c


def problem_for_task(task, scene, learned: LearnedConstraints | None, rng: np.random.Generator,
                     n_goals: int = 3, q_start: np.ndarray | None = None, q_goals=None) -> PlanningProblem:
    """Start configuration (the most comfortable collision-free IK solution of the start pose), several
    goal configurations, the world-frame pose constraint and guiding TSRs (placed through the task's
    reference frame), IK and goal sampling for the planners, and the task's hard requirement. ``scene``
    must have been built ``with_robot=True``. ``q_start``/``q_goals`` override the IK (e.g. to give
    parallel planners the same problem)."""
    from robots.kinematics import IKConfig
    from tasks.reach import start_goal_configurations

    robot, checker = scene.robot, scene.checker
    if q_start is None or q_goals is None:
        sg = start_goal_configurations(scene, rng, n_solutions=max(1, n_goals))
        if not sg["start"]:
            raise PlanningError(f"{task.name}: IK found no collision-free arm configuration for the start pose "
                                f"(the object at its start pose, held with the task's grasp)")
        if not sg["goal"]:
            raise PlanningError(f"{task.name}: IK found no collision-free arm configuration for the goal pose")
        q_start = sg["start"][0] if q_start is None else q_start
        q_goals = sg["goal"] if q_goals is None else q_goals
    cons, guiding, demo = (), (), ()
    if learned is not None:
        cons = (learned.pose_constraint,)
        guiding = tuple(None if t is None else t.in_frame(task.T_world_ref) for _, t in learned.guiding)
        demo = tuple(np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj[s:e]) for (s, e), _ in learned.guiding)
    ik_cfg = IKConfig(max_restarts=1, max_iters=60)

    cont = robot.limits.continuous

    def unwrap(q, ref):
        """Continuous joints moved by whole turns to lie within pi of ``ref`` (IK returns them in [-pi, pi])."""
        q = np.array(q, dtype=float)
        q[cont] = ref[cont] + (q[cont] - ref[cont] + np.pi) % (2 * np.pi) - np.pi
        return q

    def ik(T_world_tool, rng_, q_seed=None):
        seed = None if q_seed is None else np.where(cont, (np.asarray(q_seed) + np.pi) % (2 * np.pi) - np.pi, q_seed)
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

    req = tilt_requirement(task.tilt_limit_deg) if task.tilt_limit_deg is not None else None
    return PlanningProblem(robot=robot.model(), checker=checker, q_start=np.asarray(q_start, dtype=float),
                           q_goals=tuple(np.asarray(g, dtype=float) for g in q_goals),
                           T_tool_object=task.T_tool_object, object_radius_m=object_radius(task),
                           clearance_m=task.tightest_clearance_m, constraints=cons, guiding=guiding, guiding_poses=demo, ik=ik,
                           sample_goal=sample_goal, requirement=req,
                           extra={"task": task.name, "tilt_limit_deg": task.tilt_limit_deg, "learned": learned})
