"""Planning for the PR2 arm holding the object (the planning issue): the problem and its Protocols,
projection onto TSR constraints, edge checking that cannot tunnel, CBiRRT with the guiding-TSR chain,
the paper's baselines, OMPL's RRTConnect, the race, and independent path validation."""
from .api import DEFAULT_METHOD, METHODS, is_applicable, plan, uses_pose_constraint
from .cbirrt import CBiRRTConfig, PlanResult, cbirrt
from .edges import EdgeChecker, PlanStats
from .guided import Stage, chain_stages, guided_cbirrt, path_length, shortcut
from .problem import PlanningProblem, RobotModel, object_pose
from .projection import ProjectionConfig, nearest_in_bounds, project
from .task_problem import problem_for_task, tilt_requirement
from .validation import ValidationReport, edge_steps, lever_arms, validate_path

__all__ = ["plan", "METHODS", "DEFAULT_METHOD", "is_applicable", "uses_pose_constraint", "cbirrt", "CBiRRTConfig",
           "PlanResult", "EdgeChecker", "PlanStats", "Stage", "chain_stages", "guided_cbirrt", "path_length",
           "shortcut", "PlanningProblem", "RobotModel", "object_pose", "ProjectionConfig", "project",
           "nearest_in_bounds", "ValidationReport", "validate_path", "edge_steps", "lever_arms", "problem_for_task",
           "tilt_requirement"]
