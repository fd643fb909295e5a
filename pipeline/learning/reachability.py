"""Can the robot reach the learned guiding TSRs? Sample each TSR, IK the samples with the task's grasp
(paper Section 4.2's reachability check, done after learning)."""
from __future__ import annotations

import numpy as np

from pipeline.core.bullet import pb
from robots.kinematics import IKConfig
from tasks import build_scene
from pipeline.core.errors import ReachabilityError

__all__ = ["tsr_reachability"]


def tsr_reachability(task, learned, rng: np.random.Generator, n_samples: int = 40, check_core: bool = True) -> list:
    """Reachable fraction of each bounded guiding TSR (None for free segments). A sample counts when IK
    with the grasp finds an arm configuration for it whose arm (not the object: inside a millimetre
    passage most of a TSR's box collides, which is the planner's business) is free of collisions. With
    ``check_core``, raise :class:`ReachabilityError` when not one of the segment's demonstrated poses (its
    core) is reachable."""
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, client, with_robot=True, attach=False)
        robot, chk = scene.robot, scene.checker
        cfg = IKConfig(max_restarts=4)

        def reachable(T_ref_obj, tries: int = 1) -> bool:
            """An IK solution whose arm is collision-free, within ``tries`` IK calls (random restarts often
            land on a colliding branch first)."""
            T_tool = task.tool_pose_for_object(task.T_world_ref @ T_ref_obj)
            for _ in range(tries):
                r = robot.ik(T_tool, rng, cfg=cfg)
                if r.success and not chk.in_collision(r.q):
                    return True
            return False

        out = []
        for (s, e), tsr in learned.guiding_ref:
            if tsr is None:
                out.append(None)
                continue
            hits = sum(reachable(tsr.sample(rng), tries=3) for _ in range(n_samples))
            out.append(hits / n_samples)
            if check_core:
                core = learned.T_ref_obj[s:e][np.linspace(0, e - s - 1, min(5, e - s)).astype(int)]
                if not any(reachable(T, tries=15) for T in core):
                    raise ReachabilityError(
                        f"{task.name}: the guiding TSR of segment [{s}, {e}) (t = {learned.times_s[s]:.2f}-"
                        f"{learned.times_s[min(e, len(learned.times_s) - 1)]:.2f} s) is out of the {robot.name} arm's reach: "
                        f"none of its demonstrated poses has a collision-free IK solution; move the robot base "
                        f"or the scene")
        return out
    finally:
        pb.disconnect(client)
