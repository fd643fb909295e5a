"""Tasks as data: the eight built-in task files of Li & Berenson (ISRR 2016) and a user's own.

``get_task(name)`` reads a built-in task, ``resolve_task(name_or_path)`` a built-in or a user's task file,
``build_scene(task, client)`` builds it in PyBullet, ``demo_path(name)`` is a task's demonstration file.
"""
from pathlib import Path

from tasks.catalog import BUILTIN_DIR, PAPER_TASKS, TASK_NAMES, TRANSFER_TASKS, get_task, resolve_task, task_file_of
from tasks.scene import Scene, build_scene
from tasks.task import Camera, DemoSpec, Obstacle, RobotPlacement, Task, with_demo_endpoints
from tasks.task_file import TaskFileError, load_task_file

__all__ = ["TASK_NAMES", "PAPER_TASKS", "TRANSFER_TASKS", "BUILTIN_DIR", "get_task", "resolve_task", "task_file_of",
           "load_task_file", "TaskFileError", "build_scene", "Scene", "Task", "Camera", "Obstacle", "DemoSpec",
           "RobotPlacement", "with_demo_endpoints", "demo_path", "demo_truth_path"]


def _task(t) -> Task:
    return t if isinstance(t, Task) else resolve_task(t)


def demo_path(task) -> Path:
    """The demonstration file a task learns from (a transfer variant uses its source task's)."""
    return _task(task).learn_task.demo.path


def demo_truth_path(task) -> Path:
    """``demo_truth.json`` beside a built-in task's generated demonstration."""
    return demo_path(task).with_name("demo_truth.json")
