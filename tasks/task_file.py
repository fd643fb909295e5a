"""Read a task file (``task.toml``, see ``docs/task-file.md``) into a :class:`~tasks.task.Task`.

The eight built-in tasks are task files in ``tasks/<name>/``; a user's task is read by the same code. Every
error names the file and the key, as ``path/task.toml: [moving] units: missing``.
"""
from __future__ import annotations

from dataclasses import replace
import logging
from pathlib import Path

import numpy as np

from pipeline.core.diskcache import digest
from pipeline.core.errors import TaskFileError
from pipeline.core.pose_scope import POSE_SCOPES
from pipeline.core.tables import Table, pose_table, sub_pose
from pipeline.core.toml_io import read_toml
from robots.robot_file import RobotFileError, resolve_robot
from tasks.geometry import Body, box
from tasks.meshes import UNITS_M, MeshFileError, load_body
from tasks.task import Camera, DemoSpec, Obstacle, RobotPlacement, Task

__all__ = ["TaskFileError", "load_task_file", "default_cameras"]

log = logging.getLogger(__name__)

_TOP = {"task", "robot", "robots", "reference", "moving", "obstacles", "grasp", "demo", "start", "goal", "camera",
        "close_camera", "learning"}



def _Table(data, file: Path, name: str) -> Table:
    return Table(data, file, name, TaskFileError)


def _geometry(t: _Table, file: Path, default_name: str, mass: bool) -> tuple[Body, object]:
    """A body from ``geometry`` (a mesh or URDF path, relative to the task file) and ``units``."""
    name = t.get("name", str, default_name)
    geom = t.get("geometry", str, required=True)
    units = t.get("units", str)
    if units is None:
        raise t.err("units", f"missing: the units of {geom}'s lengths, one of {', '.join(UNITS_M)}")
    if units not in UNITS_M:
        raise t.err("units", f"{units!r} is not one of {', '.join(UNITS_M)}")
    rgba = t.floats("rgba", 4, default=[0.6, 0.6, 0.65, 1.0])
    mass_kg = t.get("mass_kg", float, 0.0 if not mass else None, required=mass)
    if mass and mass_kg <= 0:
        raise t.err("mass_kg", f"must be positive, not {mass_kg}")
    max_dev = t.get("max_deviation_m", float, 5e-5)
    T_geom = sub_pose(t, "T_body_geometry")
    path = (file.parent / geom).resolve()
    try:
        return load_body(path, name, UNITS_M[units], T_body_geometry=T_geom, rgba=tuple(rgba), mass_kg=mass_kg or 0.0,
                         max_deviation_m=max_dev, where=f"{file}: [{t.name}] geometry")
    except MeshFileError as exc:
        raise TaskFileError(str(exc)) from exc


def _obstacle(t: _Table, file: Path, k: int) -> tuple[Obstacle, object]:
    name = t.get("name", str, f"obstacle_{k}")
    T = sub_pose(t, "pose", required=True)
    if t.has("box_half_extents_m"):
        if t.has("geometry"):
            raise t.err("geometry", "give box_half_extents_m or geometry, not both")
        h = t.floats("box_half_extents_m", 3)
        if np.any(h <= 0):
            raise t.err("box_half_extents_m", f"must be positive, not {h.tolist()}")
        rgba = t.floats("rgba", 4, default=[0.75, 0.2, 0.2, 1.0])
        t.done()
        return Obstacle(name, Body(name, (box([0, 0, 0], h),), tuple(rgba)), T), None
    body, rep = _geometry(t, file, name, mass=False)
    t.done()
    return Obstacle(name, body, T), rep


def default_cameras(T_world_focus: np.ndarray, T_world_base: np.ndarray, close_offset=(-0.22, -0.30, 0.14),
                    far_offset=(0.75, -1.65, 0.55), shoulder_base=(0.0, -0.19, 0.95)) -> tuple[Camera, Camera]:
    """An overview from the robot's right-front showing the robot and the scene side by side, and a close-up
    of the passage mouth at ``T_world_focus``. ``shoulder_base``: the arm's shoulder in the base frame (the
    PR2's right shoulder by default)."""
    f = T_world_focus[:3, 3]
    shoulder = (T_world_base @ np.r_[np.asarray(shoulder_base, dtype=float), 1.0])[:3]
    yaw = np.arctan2(T_world_base[1, 0], T_world_base[0, 0])  # the offsets turn with the robot
    Rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
    far_offset, close_offset = Rz @ np.asarray(far_offset, dtype=float), Rz @ np.asarray(close_offset, dtype=float)
    target = (f + shoulder) / 2 + [0.05, 0.0, -0.15]
    return (Camera(tuple(target + np.array(far_offset)), tuple(target), fov_deg=48.0),
            Camera(tuple(f + np.array(close_offset)), tuple(f), fov_deg=40.0))


def _camera(t: _Table | None) -> Camera | None:
    if t is None:
        return None
    cam = Camera(tuple(t.floats("eye_m", 3, required=True)), tuple(t.floats("target_m", 3, required=True)),
                 tuple(t.floats("up", 3, default=[0.0, 0.0, 1.0])), t.get("fov_deg", float, 45.0))
    t.done()
    return cam


def _digest(file: Path, data: bytes, bodies, learn_from: Task | None) -> str:
    return digest(data, [b.digest() for b in bodies], "" if learn_from is None else learn_from.digest, length=16)


def _demo(t: _Table | None, file: Path, stack: tuple) -> tuple[DemoSpec | None, Task | None, tuple]:
    """``[demo]``: a mocap file and its body names, or ``task`` (a transfer task learns from another task
    file's demonstration)."""
    if t is None:
        return None, None, ()
    if t.has("task"):
        other = (file.parent / t.get("task", str)).resolve()
        if other.is_dir():
            other = other / "task.toml"
        for k in ("file", "moving_body", "reference_body"):
            if t.has(k):
                raise t.err(k, "a transfer task ([demo] task) takes its demonstration from that task's file")
        if other in stack:
            raise t.err("task", f"{other} refers back to {file}")
        source = load_task_file(other, _stack=stack)
        more = _more_demos(t, file, source.demo)
        t.done()
        return None, source, source.more_demos + more
    path = (file.parent / t.get("file", str, required=True)).resolve()
    if not path.is_file():
        raise t.err("file", f"demonstration {path} does not exist")
    spec = DemoSpec(path=path, moving_body=t.get("moving_body", str, required=True),
                    reference_body=t.get("reference_body", str, required=True),
                    T_body_object=sub_pose(t, "T_body_object", identity=True),
                    T_body_reference=sub_pose(t, "T_body_reference", identity=True),
                    hand_body=t.get("hand_body", str),
                    T_hand_tool=sub_pose(t, "T_hand_tool", identity=True))
    more = _more_demos(t, file, spec)
    t.done()
    return spec, None, more


def _more_demos(t: _Table, file: Path, first: DemoSpec) -> tuple:
    """``[demo] more``: further demonstrations of the same task, each ``{ file = ... }`` with the body
    names and pivots of the first unless it gives its own."""
    out = []
    for k, d in enumerate(t.get("more", list, [])):
        if not isinstance(d, dict):
            raise t.err("more", f"entry {k} must be a table such as {{ file = \"take2.csv\" }}")
        e = _Table(d, file, f"demo.more.{k}")
        path = (file.parent / e.get("file", str, required=True)).resolve()
        if not path.is_file():
            raise e.err("file", f"demonstration {path} does not exist")
        out.append(replace(first, path=path, moving_body=e.get("moving_body", str, first.moving_body),
                           reference_body=e.get("reference_body", str, first.reference_body),
                           T_body_object=sub_pose(e, "T_body_object") if e.has("T_body_object") else first.T_body_object,
                           T_body_reference=(sub_pose(e, "T_body_reference") if e.has("T_body_reference")
                                             else first.T_body_reference)))
        e.done()
    return tuple(out)


def _learning(t: _Table | None, inherited: str) -> str:
    """``[learning] pose_constraint``: where the pose constraint holds (a transfer task inherits its source's)."""
    if t is None:
        return inherited
    scope = t.get("pose_constraint", str, inherited)
    if scope not in POSE_SCOPES:
        raise t.err("pose_constraint", f"{scope!r} is not one of {', '.join(POSE_SCOPES)} (task: the whole path, "
                    "the paper's; passage: only in the guided segments; off: nowhere)")
    t.done()
    return scope


def _opening(t: _Table, required: bool) -> float | None:
    """``opening_m`` of ``[grasp]`` or ``[robots.<name>]``: the gripper's opening, 0 to 0.2 m."""
    opening = t.get("opening_m", float, required=required)
    if opening is not None and not 0.0 <= opening <= 0.2:
        raise t.err("opening_m", f"{opening} m is outside 0..0.2 m")
    return opening


def _grasp(t: _Table, demo: DemoSpec | None) -> tuple[np.ndarray | None, float]:
    opening = _opening(t, required=True)
    T = sub_pose(t, "T_tool_object")
    t.done()
    if T is None and (demo is None or demo.hand_body is None):
        raise t.err("T_tool_object", "missing: give the grasp, or name a tracked hand body in [demo] hand_body")
    return T, opening


def _robot(t: _Table, file: Path, name: str | None = None) -> RobotPlacement:
    """``[robot]`` (``name`` None: it names the robot) or ``[robots.<name>]``: the robot (a built-in name, or
    ``file``, a robot file beside the task file), its base pose and the held joints it sets."""
    ref = None
    if name is None:
        name = t.get("name", str, "pr2")
    if t.has("file"):
        ref = str((file.parent / t.get("file", str)).resolve())
    try:
        spec = resolve_robot(ref or name)
    except RobotFileError as exc:
        raise t.err("file" if ref else "name", str(exc)) from None
    if spec.name != name:
        raise t.err("file", f"{ref} is robot {spec.name!r}, not {name!r}")
    T = sub_pose(t, "base", identity=True)
    grasp = sub_pose(t, "T_tool_object") if t.name.startswith("robots.") else None  # its own grasp
    opening = _opening(t, required=False) if t.name.startswith("robots.") else None
    jt = t.sub("joints")
    joints = {}
    if jt is not None:
        for j in list(jt.data):
            v = jt.get(j, float)
            if j not in spec.fixed:
                raise jt.err(j, f"not a held joint of robot {spec.name} (held: {', '.join(spec.fixed) or 'none'})")
            lo, hi = spec.joint_limits(j)
            if not lo - 1e-9 <= v <= hi + 1e-9:
                raise jt.err(j, f"{v} is outside the joint's limits {lo:g}..{hi:g}")
            joints[j] = v
        jt.done()
    t.done()
    return RobotPlacement(name, T, joints, ref or "", T_tool_object=grasp, opening_m=opening)


def _robot_camera(p: RobotPlacement, T_world_focus: np.ndarray) -> Camera:
    """The overview for a robot the task file places besides its default one: from that robot's side."""
    spec = resolve_robot(p.robot_ref)
    kin = spec.kinematics(p.joints)
    shoulder = kin.joint_origins(spec.rest)[min(1, kin.dof - 1)]
    return default_cameras(T_world_focus, p.T_world_base, shoulder_base=shoulder)[0]


def _placements(root: _Table, file: Path, opening_m: float) -> tuple[RobotPlacement, ...]:
    """The default robot's placement (``[robot]``) first, then every ``[robots.<name>]``; each robot's
    gripper must open to the grasp's width."""
    out = [_robot(root.sub("robot") or _Table({}, file, "robot"), file)]
    others = root.sub("robots")
    if others is not None:
        for name in list(others.data):
            if name == out[0].name:
                raise others.err(name, f"robot {name!r} is already placed by [robot]")
            out.append(_robot(others.sub(name), file, name))
        others.done()
    for k, p in enumerate(out):
        g = resolve_robot(p.robot_ref).gripper
        w, key = (opening_m, "[grasp]") if p.opening_m is None else (p.opening_m, f"[robots.{p.name}]")
        if g is not None and w > g.max_opening_m + 1e-9:
            hint = f"; give it its own opening_m and T_tool_object in [robots.{p.name}]" if key == "[grasp]" and k else ""
            raise TaskFileError(f"{file}: {key} opening_m: {w} m is wider than robot {p.name}'s gripper "
                                f"opens ({g.max_opening_m} m){hint}")
    return tuple(out)


def _read(file: Path) -> tuple[dict, bytes]:
    return read_toml(file, TaskFileError, "task file")


def load_task_file(path: Path | str, _stack: tuple = ()) -> Task:
    """The task of a task file. Raises :class:`TaskFileError` (an ``InputError``) naming the file and key."""
    file = Path(path).resolve()
    doc, data = _read(file)
    unknown = sorted(set(doc) - _TOP)
    if unknown:
        raise TaskFileError(f"{file}: [{unknown[0]}]: unknown table (tables: {', '.join(sorted(_TOP))})")
    root = _Table(doc, file, "")
    task_t = root.sub("task", required=True)
    name = task_t.get("name", str, file.parent.name)
    description = task_t.get("description", str, "")
    release = task_t.get("release_at_goal", bool, False)
    tilt = task_t.get("tilt_limit_deg", float)
    task_t.done()
    ref_t = root.sub("reference", required=True)
    T_world_refbody = sub_pose(ref_t, "pose", required=True)
    T_refbody_ref = sub_pose(ref_t, "frame", identity=True)
    reference, rep_ref = _geometry(ref_t, file, "reference", mass=False)
    ref_t.done()
    mov_t = root.sub("moving", required=True)
    moving, rep_mov = _geometry(mov_t, file, "object", mass=True)
    mov_t.done()
    obstacles, reps = [], [rep_ref, rep_mov]
    for k, o in enumerate(root.get("obstacles", list, [])):
        ob, rep = _obstacle(_Table(o, file, f"obstacles.{k}"), file, k)
        obstacles.append(ob)
        reps.append(rep)
    demo, learn_from, more_demos = _demo(root.sub("demo", required=True), file, _stack + (file,))
    pose_scope = _learning(root.sub("learning"), "task" if learn_from is None else learn_from.pose_scope)
    T_tool_object, opening = _grasp(root.sub("grasp", required=True), demo)
    placements = _placements(root, file, opening)
    robot = placements[0]
    start, goal = pose_table(root.sub("start")), pose_table(root.sub("goal"))
    if learn_from is not None:
        for what, T in (("start", start), ("goal", goal)):
            if T is None:
                raise TaskFileError(f"{file}: [{what}]: missing: a transfer task ([demo] task) gives its own {what}")
    focus = T_world_refbody @ T_refbody_ref @ (start if start is not None else np.eye(4))
    far, close = default_cameras(focus, robot.T_world_base)
    camera = _camera(root.sub("camera")) or far
    close_camera = _camera(root.sub("close_camera")) or close
    placements = tuple(p if k == 0 else replace(p, camera=_robot_camera(p, focus)) for k, p in enumerate(placements))
    root.used |= _TOP
    bodies = [reference, moving] + [o.body for o in obstacles]
    return Task(name=name, description=description, robot=robot, reference=reference, moving=moving,
                T_world_refbody=T_world_refbody, T_refbody_ref=T_refbody_ref, T_ref_start=start, T_ref_goal=goal,
                T_tool_object=T_tool_object, gripper_opening_m=opening, camera=camera, close_camera=close_camera,
                demo=demo, obstacles=tuple(obstacles), tilt_limit_deg=tilt, pose_scope=pose_scope, more_demos=more_demos,
                release_at_goal=release,
                learn_from=learn_from, source=file, digest=_digest(file, data, bodies, learn_from), placements=placements,
                decomposition=tuple(r for r in reps if r is not None))
