"""Start a task of your own from a demonstration and two meshes: writes DIR/task.toml (to read and edit)
and DIR/task.png (the scene, with the demonstrated path drawn on the geometry: a rigid body whose pivot is
not at the mesh's origin shows at once as a path beside the passage).

The reference body keeps its orientation in the mocap world (the learned orientation constraint is
measured against gravity) and is turned about the vertical and placed so that the end of the
demonstration nearest the reference body is in the PR2's reach, with the free end towards the robot. The
grasp, unless ``--hand-body`` names a tracked hand, is the first of a few dozen candidates (the tool's axes
along the object's: from the robot's side at the object's origin and backed off along the approach, from
above just below the object's top, from the side at its near end) with which the robot holds the object
at the start and at the goal without a collision. Exit code 0 when written, 2 on bad input (nothing
written)."""
from __future__ import annotations

import argparse
import itertools
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh

import mocap_io
from mocap_io.atomic import atomic_write_text
from mocap_io.transforms import make_pose, rpy_to_matrix
from pipeline.core.bullet import pb
from tasks import build_scene, resolve_task, with_demo_endpoints
from tasks.meshes import UNITS_M, load_body, read_parts
from tasks.reach import grasp_inside_object, start_goal_configurations
from pipeline.learning.demonstration import align, load_demonstration, static_pose
from pipeline.core.errors import PipelineError
from pipeline.cli.show_task import picture
from pipeline.core.toml_io import DELETE, pose_text, toml_item
from tasks.templates import fill

__all__ = ["main", "guess_units"]

#: where the end of the demonstration nearest the reference body goes in the world (in the PR2's reach)
TARGET_XYZ_M = np.array([0.66, -0.22, 0.75])


def guess_units(path: Path, where: str = "") -> tuple[str, float]:
    """The units a mesh is most likely in, from its size: mm when its largest extent exceeds 5 units.
    ``where`` prefixes the error for a file that cannot be read (default: the path)."""
    parts = read_parts(Path(path), 1.0, np.eye(4), where or str(path))
    V = np.concatenate([np.asarray(g.vertices) for g in parts])
    ext = float(np.max(np.ptp(V, axis=0))) if len(V) else 0.0
    return ("mm" if ext > 5.0 else "m"), ext


def _units(path: Path, given: str | None, what: str, say) -> str:
    if given is not None:
        return given
    if path.suffix.lower() == ".urdf":  # a URDF carries its meshes' scales: it is in metres
        return "m"
    u, ext = guess_units(path, f"--{what}-mesh")
    say(f"{what}: units {u!r} assumed from its size ({ext:.4g} units across); pass --{what}-units to change")
    return u


def _pieces_mesh(body) -> trimesh.Trimesh:
    """The convex pieces of a loaded body (metres) as one mesh, whatever file the body came from."""
    return trimesh.util.concatenate([trimesh.convex.convex_hull(p) for p in body.pieces])


def _placement(take, a, ref_body) -> tuple[np.ndarray, np.ndarray]:
    """``T_world_refbody`` and the demonstrated path in the reference frame (N, 4, 4)."""
    demo = align(take, a.moving_body, a.reference_body)
    T_ref_path = demo.T_ref_obj
    R_mocap = static_pose(take.body(a.reference_body))[:3, :3]
    mesh = _pieces_mesh(ref_body)
    ends = np.array([T_ref_path[0, :3, 3], T_ref_path[-1, :3, 3]])
    d = np.abs(trimesh.proximity.signed_distance(mesh, ends)) if len(mesh.faces) else np.zeros(2)
    inner, free = (0, 1) if d[0] <= d[1] else (1, 0)
    out = R_mocap @ (ends[free] - ends[inner])  # from the passage towards the free end, in the Z-up world
    yaw = np.arctan2(-out[1], -out[0]) if np.hypot(out[0], out[1]) > 1e-6 else 0.0
    Rz = rpy_to_matrix(np.array([0.0, 0.0, -yaw]))
    R = Rz @ R_mocap  # the free end now lies towards -x, the robot
    p = TARGET_XYZ_M - R @ ends[inner]
    return make_pose(R, p), T_ref_path


BACKOFFS_M = (0.0, 0.01, 0.02, 0.03, 0.045)  # the tool origin this far behind the object's origin
TOP_DEPTHS_M = (0.005, 0.015, 0.03)  # from above: the fingertips this far below the object's top
MAX_OPENING_M = 0.085  # the widest grip tried (the PR2's)


def _orientations(R_obj: np.ndarray, score) -> list[np.ndarray]:
    """Tool orientations whose axes are the object's (signed and permuted), best ``score(x, y, z)`` first
    (world-frame tool axes; x the approach, y the fingers' closing direction, z the palm's normal)."""
    found = {}
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=2):
            x, z = signs[0] * R_obj[:, perm[0]], signs[1] * R_obj[:, perm[2]]
            R_tool = np.column_stack([x, np.cross(z, x), z])
            found.setdefault(tuple(np.round(R_tool, 9).ravel()), (-score(*R_tool.T), len(found), R_tool))
    return [v[2] for v in sorted(found.values(), key=lambda v: v[:2])]


def _grip(P: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, float] | None:
    """Centre the fingers (tool y) on the object's points ``P`` (tool axes, object origin at 0) that lie
    between the finger pads with the tool origin at ``c``: (the tool origin, the opening), or None when no
    point lies there or the object is too wide."""
    Q = P - c
    pads = (Q[:, 0] > -0.02) & (Q[:, 0] < 0.005) & (np.abs(Q[:, 2]) < 0.01)
    if not pads.any():
        return None
    lo, hi = Q[pads, 1].min(), Q[pads, 1].max()
    if hi - lo + 0.004 > MAX_OPENING_M:
        return None
    return c + np.array([0.0, (lo + hi) / 2, 0.0]), hi - lo + 0.004


def _grasp_candidates(T_world_ref: np.ndarray, T_ref_path: np.ndarray, moving: trimesh.Trimesh,
                      n_orientations: int = 4) -> list[tuple[np.ndarray, float]]:
    """Grasps to try, the likeliest first, as (T_tool_object, opening):

    1. from the robot's side: the tool's axes the object's nearest to pointing away from the robot (+x) with
       the tool's z up, at the start; the tool origin at the object's origin and backed off along the
       approach by :data:`BACKOFFS_M`; the opening the object's whole width across the fingers plus 4 mm;
    2. from above (a wheel's rim, a disc's edge, a cup's rim): the approach nearest straight down, the
       fingertips :data:`TOP_DEPTHS_M` below the object's top, centred on what lies between the pads;
    3. from the side again, at the object's near end and at mid and three-quarter height (a handle, a neck),
       centred so.
    """
    R_obj = (T_world_ref @ T_ref_path[0])[:3, :3]
    V = np.asarray(moving.vertices, dtype=float)
    if len(moving.faces):
        V = np.r_[V, trimesh.sample.sample_surface(moving, 3000, seed=0)[0]]
    side = _orientations(R_obj, lambda x, y, z: x[0] + z[2])[:n_orientations]
    out = []
    for R_tool in side:
        R = R_tool.T @ R_obj
        width = float(np.ptp((R @ V.T)[1])) if len(V) else 0.02
        out += [(make_pose(R, [d, 0.0, 0.0]), min(MAX_OPENING_M, width + 0.004)) for d in BACKOFFS_M]
    points = []  # (tool orientation, tool origin in tool axes from the object's origin)
    for R_tool in _orientations(R_obj, lambda x, y, z: -x[2] + 0.1 * z[0])[:2]:
        P = V @ (R_tool.T @ R_obj).T
        mid = (P.min(axis=0) + P.max(axis=0)) / 2
        points += [(R_tool, P, np.array([P[:, 0].min() + d, mid[1], mid[2]])) for d in TOP_DEPTHS_M]
    for R_tool in side:
        P = V @ (R_tool.T @ R_obj).T
        lo, hi = P.min(axis=0), P.max(axis=0)
        points += [(R_tool, P, np.array([lo[0] + d, (lo[1] + hi[1]) / 2, z]))
                   for z in ((lo[2] + hi[2]) / 2, hi[2] - 0.25 * (hi[2] - lo[2])) for d in (0.01, 0.025)]
    for R_tool, P, c in points:
        g = _grip(P, c)
        if g is not None:
            out.append((make_pose(R_tool.T @ R_obj, -g[0]), g[1]))
    return out


def _reachable_grasp(task_file: Path, candidates: list) -> int | None:
    """The first candidate grasp with which the task's robot holds the object at the start and at the goal
    with a collision-free IK solution (a few IK tries each), its fingers not inside the object, or None."""
    task = resolve_task(task_file)
    demo = load_demonstration(task)
    task = with_demo_endpoints(task, demo.T_ref_obj)
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, client, with_robot=True)
        rng = np.random.default_rng(0)
        for k, (T, opening) in enumerate(candidates):
            scene.task = replace(task, T_tool_object=T)
            scene.checker.T_tool_object = T
            scene.robot.set_gripper(opening)
            sg = start_goal_configurations(scene, rng, n_solutions=1, max_tries=6, escalate=0)
            if sg["start"] and sg["goal"] and not grasp_inside_object(scene, sg["start"][0]):
                return k
    finally:
        pb.disconnect(client)
    return None


def _rel(p: Path, out: Path) -> str:
    return os.path.relpath(p.resolve(), out.resolve())


def _write(a, say) -> Path:
    for f in (a.demo, a.object_mesh, a.reference_mesh):
        if not f.is_file():
            raise PipelineError(f"{f}: no such file")
    take = mocap_io.read(a.demo)
    for b, flag in ((a.moving_body, "--moving-body"), (a.reference_body, "--reference-body"),
                    (a.hand_body, "--hand-body")):
        if b is not None and b not in take.bodies:
            raise PipelineError(f"{a.demo}: {flag}: no rigid body named {b!r}; bodies: {', '.join(take.body_names)}")
    ou = _units(a.object_mesh, a.object_units, "object", say)
    ru = _units(a.reference_mesh, a.reference_units, "reference", say)
    obj, rep_o = load_body(a.object_mesh, "object", UNITS_M[ou], where=f"{a.object_mesh}")
    ref, rep_r = load_body(a.reference_mesh, "reference", UNITS_M[ru], where=f"{a.reference_mesh}")
    for rep in (rep_o, rep_r):
        say(f"{rep.source}: {rep.method}, {rep.n_pieces} convex pieces, {rep.deviation_m * 1000:.3f} mm from the mesh")
    T_world_ref, T_ref_path = _placement(take, a, ref)
    mov_mesh = _pieces_mesh(obj)
    # water's density as a first guess (the volume of the convex pieces)
    mass = a.mass_kg if a.mass_kg is not None else max(0.01, 1000.0 * mov_mesh.volume)
    if a.hand_body:
        T, opening, why, candidates = None, 0.04, "", []  # measured from the hand body
    else:
        candidates = _grasp_candidates(T_world_ref, T_ref_path, mov_mesh)
        (T, opening), why = candidates[0], "a first guess: the gripper at the object's origin, pointing away"
    out = a.out
    out.mkdir(parents=True, exist_ok=True)
    name = a.name or out.resolve().name
    fields = {"task.name": name, "task.description": f"{name}: my own task (edit this line)",
              "reference.name": a.reference_body, "reference.geometry": _rel(a.reference_mesh, out),
              "reference.units": ru, "reference.pose": toml_item(pose_text(T_world_ref, "rotation")),
              "moving.name": a.moving_body, "moving.geometry": _rel(a.object_mesh, out), "moving.units": ou,
              "moving.mass_kg": float(f"{mass:.4g}"), "demo.file": _rel(a.demo, out),
              "demo.moving_body": a.moving_body, "demo.reference_body": a.reference_body}
    if a.hand_body:
        fields.update({"demo.hand_body": a.hand_body, "grasp.T_tool_object": DELETE})
    path = atomic_write_text(out / "task.toml", _task_text(fields, T, opening, why))
    if a.hand_body:
        return path
    k = _reachable_grasp(path, candidates)
    if k is None:
        say("grasp: none of the candidate grasps holds the object at the start and the goal without a collision; "
            "edit [grasp] in the task file")
        return path
    T, opening = candidates[k]
    say(f"grasp: candidate {k + 1} of {len(candidates)} reaches the start and the goal without a collision "
        f"(the tool {np.linalg.norm(T[:3, 3]) * 1000:.0f} mm from the object's origin, opening {opening * 1000:.0f} mm)")
    why = (f"chosen by new_task.py: the first of {len(candidates)} candidates held at the start and the goal "
           "without a collision")
    return atomic_write_text(out / "task.toml", _task_text(fields, T, opening, why))


def _task_text(fields: dict, T_tool_object: np.ndarray | None, opening: float, why: str) -> str:
    """The task file: the template filled with ``fields``, the grasp (None: measured from the hand body) and
    why it is the one written."""
    grasp = {"grasp.opening_m": float(f"{opening:.4g}")}
    if T_tool_object is not None:
        grasp["grasp.T_tool_object"] = toml_item(pose_text(T_tool_object, "rotation"))
    comments = ({"grasp.T_tool_object": why} if T_tool_object is not None else
                {"grasp.opening_m": "the grasp is measured from the hand body in the demonstration ([demo] hand_body)"})
    return fill("new_task", {**fields, **grasp}, comments)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-new-task", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--demo", type=Path, required=True, metavar="TAKE", help="the mocap export (any format mocap_io reads)")
    ap.add_argument("--moving-body", required=True, help="the rigid body on the moving object")
    ap.add_argument("--reference-body", required=True, help="the rigid body on the reference object")
    ap.add_argument("--object-mesh", type=Path, required=True, metavar="F", help="the moving object (STL, OBJ, URDF)")
    ap.add_argument("--reference-mesh", type=Path, required=True, metavar="F", help="the reference object")
    ap.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for task.toml and task.png")
    ap.add_argument("--object-units", choices=list(UNITS_M), default=None, help="default: guessed from the size")
    ap.add_argument("--reference-units", choices=list(UNITS_M), default=None, help="default: guessed from the size")
    ap.add_argument("--hand-body", default=None, help="a tracked body on the hand: the grasp is measured from it")
    ap.add_argument("--mass-kg", type=float, default=None, help="the object's mass (default: its volume in water)")
    ap.add_argument("--name", default=None, help="the task's name (default: the folder's)")
    ap.add_argument("--no-picture", action="store_true", help="skip task.png")
    a = ap.parse_args(argv)
    if (a.out / "task.toml").exists():
        print(f"error: {a.out / 'task.toml'} exists; edit it, or give another --out", file=sys.stderr)
        return 2
    try:
        f = _write(a, print)
    except (PipelineError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote {f}")
    if not a.no_picture:
        try:
            picture(f, a.out / "task.png", width=640)
        except PipelineError as e:
            print(f"{f}: written, but it does not load yet: {e}", file=sys.stderr)
            return 1
    print(f"next: look at the picture, edit {f}, then: python scripts/run_task.py {f}")
    return 0
