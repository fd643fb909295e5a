"""How narrow is a passage? The fraction of small random perturbations of the object that collide."""
from __future__ import annotations

import numpy as np

from pipeline.core.bullet import pb
from mocap_io.transforms import axis_angle_matrix, make_pose
from tasks import get_task
from tasks.generators import generator_clearance_m
from tasks.scene import Scene, build_scene

__all__ = ["perturbation_collision_rate", "passage_report", "PASSAGE_CHECKS"]

#: (task, max translation m, max rotation rad, required collision rate) the passage checks
PASSAGE_CHECKS = (("remove_nut", 0.01, np.radians(5), 0.90), ("unhang_tire", 0.01, np.radians(5), 0.90),
                  ("retrieve_cup", 0.02, np.radians(10), 0.50))


def perturbation_collision_rate(scene: Scene, T_world_obj: np.ndarray, max_t_m: float, max_r_rad: float,
                                rng: np.random.Generator, n: int = 300) -> float:
    """Perturbations in the object frame: translation uniform in the cube +-max_t_m, rotation about a
    uniform random axis by an angle uniform in [0, max_r_rad]. Returns the colliding fraction."""
    hits = 0
    for _ in range(n):
        P = make_pose(axis_angle_matrix(rng.normal(size=3), rng.uniform(0.0, max_r_rad)),
                      rng.uniform(-max_t_m, max_t_m, 3))
        hits += scene.object_in_collision(T_world_obj @ P)
    return hits / n


def passage_report(n: int = 2000, seed: int = 0) -> list[dict]:
    """The passage test at the seated pose of each passage, with ``n`` perturbations."""
    rng = np.random.default_rng(seed)
    out = []
    for name, mt, mr, need in PASSAGE_CHECKS:
        task = get_task(name)
        c = pb.connect(pb.DIRECT)
        try:
            scene = build_scene(task, c)
            r = perturbation_collision_rate(scene, task.T_world_start, mt, mr, rng, n)
        finally:
            pb.disconnect(c)
        out.append({"task": name, "max_translation_m": mt, "max_rotation_deg": float(np.degrees(mr)),
                    "samples": n, "collision_rate": r, "required": need, "clearance_m": generator_clearance_m(task)})
    return out
