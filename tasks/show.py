"""A task's picture: the scene with the robot holding the object at the start, the goal as a green ghost,
and the demonstrated path drawn as a line of object poses; an overview and a close-up of the passage."""
from __future__ import annotations

import json
import logging
from pathlib import Path

import cv2
import numpy as np

from pipeline.core.bullet import pb
from mocap_io.atomic import atomic_write_bytes
from tasks import demo_truth_path
from tasks.generators import noiseless_path
from tasks.geometry import Body, create_body
from tasks.reach import start_goal_configurations
from tasks.render import caption, project, render
from tasks.scene import build_scene
from tasks.task import Task

__all__ = ["task_picture", "save_task_picture"]

log = logging.getLogger(__name__)


def _draw_path(img: np.ndarray, cam, T_world_path: np.ndarray, axis_len: float, every: int) -> None:
    h, w = img.shape[:2]
    px, ok = project(T_world_path[:, :3, 3], cam, w, h)
    pts = px[ok].astype(np.int32)
    if len(pts) > 1:
        cv2.polylines(img, [pts.reshape(-1, 1, 2)], False, (255, 140, 0), 2, cv2.LINE_AA)
    for T in T_world_path[::every]:
        o = T[:3, 3]
        ends = [o + axis_len * T[:3, k] for k in range(3)]
        p, okk = project(np.array([o] + ends), cam, w, h)
        if not np.all(okk):
            continue
        for k, col in enumerate([(230, 40, 40), (40, 200, 40), (40, 80, 240)]):
            cv2.line(img, tuple(p[0].astype(int)), tuple(p[k + 1].astype(int)), col, 1, cv2.LINE_AA)


def _banner(width: int, lines: list[str]) -> np.ndarray:
    img = np.full((26 + 24 * len(lines), width, 3), 250, dtype=np.uint8)
    y = 30
    for i, s in enumerate(lines):
        cv2.putText(img, s, (12, y), cv2.FONT_HERSHEY_SIMPLEX, 0.75 if i == 0 else 0.55, (20, 20, 20), 2 if i == 0 else 1,
                    cv2.LINE_AA)
        y += 26
    return img


def _recolor_robot(scene) -> None:
    """A plain palette: the right arm in blue, the rest light grey."""
    c, body = scene.client, scene.robot.body
    for j in [-1] + list(range(pb.getNumJoints(body, physicsClientId=c))):
        name = scene.robot.link_name.get(j, "")
        col = [0.4, 0.55, 0.85, 1] if name.startswith("r_") else [0.8, 0.8, 0.82, 1]
        pb.changeVisualShape(body, j, rgbaColor=col, physicsClientId=c)


def _demo_path(task: Task, T_ref_path, mouth_index):
    """The demonstrated path in the world and the pose to show in the close-up: the given path (a user's
    demonstration, aligned), else the generator's noiseless path of a built-in demonstration."""
    if T_ref_path is not None:
        path = task.T_world_ref @ np.asarray(T_ref_path, dtype=float)
        i = len(path) // 2 if mouth_index is None or mouth_index < 0 else int(mouth_index)
        return path, path[i]
    tp = demo_truth_path(task)
    if not tp.exists():
        return None, task.T_world_start if task.T_ref_start is not None else task.T_world_ref
    truth = json.loads(tp.read_text())
    times, T_ref = noiseless_path(truth)
    path = task.T_world_ref @ T_ref
    return path, path[int(np.argmin(np.abs(times - truth["passage_time_s"])))]


def task_picture(task: Task, rng: np.random.Generator, width: int = 800, height: int = 600, *,
                 T_ref_path: np.ndarray | None = None, mouth_index: int | None = None,
                 clearance_m: float | None = None) -> np.ndarray:
    """RGB image (height, 2*width, 3): overview and passage close-up of the task. ``T_ref_path`` (N, 4, 4)
    is the demonstrated path in the reference frame to draw (default: a built-in demonstration's noiseless
    path); the close-up shows the object at ``mouth_index`` of it."""
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, client, with_robot=True, for_rendering=True)
        sg = start_goal_configurations(scene, rng, n_solutions=1)
        if sg["start"]:
            scene.checker.set_configuration(sg["start"][0])
        else:
            log.warning("%s: no collision-free IK solution for the start pose; robot shown beside", task.name)
        _recolor_robot(scene)
        g = task.moving
        ghost = create_body(client, Body(g.name + "_goal", g.pieces, (0.3, 0.85, 0.35, 1.0)), task.T_world_goal,
                            collision=False)
        path, T_mouth = _demo_path(task, T_ref_path, mouth_index)
        views = []
        for cam, axis_len, every, title in ((task.camera, 0.03, 60, f"overview: {scene.robot.name} at the start, goal in green"),
                                             (task.close_camera, 0.012, 25,
                                              "close-up: object at the passage mouth (robot hidden)")):
            if cam is task.close_camera:  # the gripper and the ghost would hide the passage
                for b in (ghost, scene.robot.body):
                    pb.resetBasePositionAndOrientation(b, [0, 0, -10], [0, 0, 0, 1], physicsClientId=client)
                scene.set_object_pose(T_mouth)
            img = render(client, cam, width, height)
            if path is not None:
                _draw_path(img, cam, path, axis_len, every)
            caption(img, [title], 8, 8, 0.6)
            views.append(img)
        demo = task.learn_task.demo
        legend = [f"{task.name}" + (f"   (transfer variant of {task.transfer_of})" if task.transfer_of else ""),
                  task.description,
                  f"orange line: demonstrated path of the object (from {demo.path.parent.name}/{demo.path.name}), "
                  "axes every 0.5 s" + (f"; tightest clearance {clearance_m * 1000:.2f} mm" if clearance_m else "")]
        body = np.concatenate(views, axis=1)
        return np.concatenate([_banner(body.shape[1], legend), body], axis=0)
    finally:
        pb.disconnect(client)


def save_task_picture(task: Task, out: Path, rng: np.random.Generator, width: int = 800, height: int = 600,
                      **kw) -> Path:
    """:func:`task_picture` as a PNG file."""
    img = task_picture(task, rng, width, height, **kw)
    ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RuntimeError("PNG encoding failed")
    return atomic_write_bytes(out, buf.tobytes())
