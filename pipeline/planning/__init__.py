"""The planners, free of PyBullet and of learning: the problem and its Protocols, projection onto TSR
constraints, edge checking that cannot tunnel, CBiRRT with the guiding-TSR chain (the paper's planner 4),
the paper's baselines, OMPL's RRTConnect, and independent path validation. A task becomes a problem in
:mod:`pipeline.plan_stage`."""
from .api import DEFAULT_METHOD, METHODS, Method, as_method, is_applicable, plan, uses_pose_constraint, validated
from .cbirrt import CBiRRTConfig, PlanResult, PlanStatus, cbirrt
from .edges import EdgeChecker, PlanStats
from .guided import Stage, chain_stages, guided_cbirrt, path_length, shortcut
from .problem import CollisionChecker, PlanningProblem, RobotModel, object_pose
from .projection import ProjectionConfig, nearest_in_bounds, project
from .validation import ValidationReport, edge_steps, lever_arms, validate_path

__all__ = ["plan", "Method", "METHODS", "DEFAULT_METHOD", "as_method", "is_applicable", "uses_pose_constraint",
           "validated", "cbirrt", "CBiRRTConfig", "PlanResult", "PlanStatus", "EdgeChecker", "PlanStats", "Stage",
           "chain_stages", "guided_cbirrt", "path_length", "shortcut", "CollisionChecker", "PlanningProblem",
           "RobotModel", "object_pose", "ProjectionConfig", "project", "nearest_in_bounds", "ValidationReport",
           "validate_path", "edge_steps", "lever_arms"]
