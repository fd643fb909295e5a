"""A 3D recording of a run for the Rerun viewer (``rerun-sdk``; open it with ``rerun run.rrd``).

Entities, all in the task's world frame (metres):

- ``world/reference``, ``world/obstacles/<name>``: the scene's meshes (the convex pieces' hulls);
- ``demo/path``: the demonstrated object positions; ``demo/poses``: the same as points;
- ``exploration/pose_<i>/{connected,feasible,colliding}``: the samples around the demonstrated pose with
  the lowest feasible-sample ratio, coloured by class as in the paper's Fig. 4 (the same samples that
  learning drew there: the same seed);
- ``guiding/segment_<k>``: each guiding TSR's position box, in its own frame;
- ``plan/path``: the planned object positions (a run only);
- ``execution/object``: the moving object's mesh, moved along the executed motion on the ``sim_time``
  timeline, and ``execution/trace``, its origin (a run only).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import rerun as rr
from scipy.spatial import ConvexHull

from mocap_io.atomic import umask_mode
from mocap_io.transforms import matrix_to_quat
from pipeline.core.bullet import pb
from tasks import build_scene
from pipeline.learning.exploration import ExplorationConfig, exploration_scales, explore_pose
from pipeline.learning.learn import LearnedConstraints, learned_clearance_m

__all__ = ["write_recording", "ENTITIES"]

#: the entities every recording holds (a run's recording adds plan/path, execution/object and execution/trace)
ENTITIES = ("world/reference", "demo/path", "demo/poses", "guiding")


def _mesh(pieces, T_world_body: np.ndarray | None = None):
    """One mesh of the convex hulls of ``pieces`` (each (k, 3) in the body frame)."""
    V, F, base = [], [], 0
    for pts in pieces:
        pts = np.asarray(pts, dtype=float)
        hull = ConvexHull(pts)
        V.append(pts)
        F.append(hull.simplices + base)
        base += len(pts)
    V = np.concatenate(V)
    if T_world_body is not None:
        V = V @ T_world_body[:3, :3].T + T_world_body[:3, 3]
    return V, np.concatenate(F)


def _log_scene(rec: rr.RecordingStream, task) -> None:
    V, F = _mesh(task.reference.pieces, task.T_world_refbody)
    rec.log("world/reference", rr.Mesh3D(vertex_positions=V, triangle_indices=F, albedo_factor=[150, 150, 160]),
            static=True)
    for o in task.obstacles:
        V, F = _mesh(o.body.pieces, o.T_world_body)
        rec.log(f"world/obstacles/{o.name}", rr.Mesh3D(vertex_positions=V, triangle_indices=F,
                                                       albedo_factor=[int(255 * c) for c in o.body.rgba[:3]]),
                static=True)


def _log_learning(rec: rr.RecordingStream, task, learned: LearnedConstraints) -> None:
    T_world_demo = np.einsum("ij,njk->nik", task.T_world_ref, learned.T_ref_obj)
    rec.log("demo/path", rr.LineStrips3D([T_world_demo[:, :3, 3]], colors=[[255, 150, 0]], radii=[0.001]), static=True)
    rec.log("demo/poses", rr.Points3D(T_world_demo[:, :3, 3], radii=0.0015, colors=[[255, 150, 0]]), static=True)
    for k, ((s, e), g) in enumerate(learned.guiding_ref):
        if g is None:
            continue
        T = task.T_world_ref @ g.T0_w
        lo, hi = g.Bw[:3, 0], g.Bw[:3, 1]
        rec.log(f"guiding/segment_{k}", rr.Boxes3D(
            centers=[T[:3, :3] @ ((lo + hi) / 2) + T[:3, 3]], half_sizes=[(hi - lo) / 2],
            quaternions=[rr.Quaternion(xyzw=matrix_to_quat(T[:3, :3]))], colors=[[60, 120, 230]],
            labels=[f"segment {k}: {learned.times_s[s]:.2f}-{learned.times_s[min(e, len(learned.times_s)) - 1]:.2f} s"]),
            static=True)


def _log_exploration(rec: rr.RecordingStream, task, learned: LearnedConstraints) -> int:
    """The samples around the pose with the lowest feasible-sample ratio (the narrowest place), with the
    seed learning used there; returns that pose's index."""
    i = int(np.argmin(learned.ratios))
    cfg = ExplorationConfig()
    seed = int(learned.meta.get("seed_exploration", 0))
    c = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, c)
        pe = explore_pose(scene, task.T_world_ref, learned.T_ref_obj[i], learned.pose_constraint_world, cfg,
                          exploration_scales(task, cfg, learned_clearance_m(task, learned)),
                          np.random.default_rng([seed, i]))
    finally:
        pb.disconnect(c)
    P = (task.T_world_ref @ pe.samples)[:, :3, 3] if len(pe.samples) else np.zeros((0, 3))
    groups = (("connected", pe.connected, [40, 180, 70]), ("feasible", pe.feasible & ~pe.connected, [240, 170, 30]),
              ("colliding", ~pe.feasible, [220, 40, 40]))
    for name, mask, color in groups:
        rec.log(f"exploration/pose_{i}/{name}", rr.Points3D(P[mask], radii=0.0008, colors=[color]), static=True)
    return i


def _log_motion(rec: rr.RecordingStream, task, planned_T, executed) -> None:
    if planned_T is not None and len(planned_T):
        rec.log("plan/path", rr.LineStrips3D([np.asarray(planned_T)[:, :3, 3]], colors=[[120, 60, 200]],
                                             radii=[0.0008]), static=True)
    if executed is None:
        return
    times, T = executed
    V, F = _mesh(task.moving.pieces)
    rec.log("execution/object", rr.Mesh3D(vertex_positions=V, triangle_indices=F, albedo_factor=[90, 90, 95]),
            static=True)
    for t, Tk in zip(times, T):
        rec.set_time("sim_time", duration=float(t))
        rec.log("execution/object", rr.Transform3D(translation=Tk[:3, 3],
                                                   quaternion=rr.Quaternion(xyzw=matrix_to_quat(Tk[:3, :3]))))
        rec.log("execution/trace", rr.Points3D([Tk[:3, 3]], radii=0.001, colors=[[30, 30, 30]]))


def write_recording(path: Path, task, learned: LearnedConstraints, planned_T_world_obj: np.ndarray | None = None,
                    executed: tuple | None = None) -> Path:
    """Write ``path`` (an ``.rrd``) atomically: the scene, the demonstration, the samples of the paper's
    Fig. 4 at the narrowest demonstrated pose, the guiding TSR boxes and, for a run, the planned object
    path (N, 4, 4) and the executed motion ``(times (n,), T_world_obj (n, 4, 4))``."""
    path = Path(path)
    rec = rr.RecordingStream("lfd_narrow_passages", recording_id=f"{task.name}-{path.stem}")
    tmp = path.with_name(f".{path.name}.rec")  # renamed over path once complete
    try:
        rec.save(str(tmp))
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        _log_scene(rec, task)
        _log_learning(rec, task, learned)
        _log_exploration(rec, task, learned)
        _log_motion(rec, task, planned_T_world_obj, executed)
        rec.flush()
        rec.disconnect()
        os.chmod(tmp, umask_mode())
        os.replace(tmp, path)
        return path
    finally:
        tmp.unlink(missing_ok=True)
