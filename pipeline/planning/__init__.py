"""The planners, free of PyBullet and of learning: the problem and its Protocols, projection onto TSR
constraints, edge checking that cannot tunnel, CBiRRT with the guiding-TSR chain (the paper's planner 4),
the paper's baselines, OMPL's RRTConnect, and independent path validation. A task becomes a problem in
:mod:`pipeline.plan_stage`."""
from pipeline.planning.api import DEFAULT_METHOD, METHODS, Method, as_method, is_applicable, plan, uses_pose_constraint, validated
from pipeline.planning.cbirrt import CBiRRTConfig, PlanResult, PlanStatus, cbirrt
from pipeline.planning.edges import EdgeChecker, PlanStats
from pipeline.planning.chain import ChainLeg, chain_legs
from pipeline.planning.guided import guided_cbirrt
from pipeline.planning.problem import CollisionChecker, PlanningProblem, RobotModel, object_pose
from pipeline.planning.shortcut import path_length, shortcut
from pipeline.planning.projection import ProjectionConfig, nearest_in_bounds, project
from pipeline.planning.validation import ValidationReport, edge_steps, lever_arms, validate_path

__all__ = ["plan", "Method", "METHODS", "DEFAULT_METHOD", "as_method", "is_applicable", "uses_pose_constraint",
           "validated", "cbirrt", "CBiRRTConfig", "PlanResult", "PlanStatus", "EdgeChecker", "PlanStats", "ChainLeg",
           "chain_legs", "guided_cbirrt", "path_length", "shortcut", "CollisionChecker", "PlanningProblem",
           "RobotModel", "object_pose", "ProjectionConfig", "project", "nearest_in_bounds", "ValidationReport",
           "validate_path", "edge_steps", "lever_arms"]
