"""The five task scenes of Li & Berenson (ISRR 2016), the three transfer variants, and their demos.

``get_task(name)`` gives the task data; ``build_scene(task, client)`` builds it in PyBullet;
``demo_path(name)`` is the task's committed demonstration (Motive CSV).
"""
from pathlib import Path

from .catalog import PAPER_TASKS, TASK_NAMES, TRANSFER_TASKS, get_task
from .scene import Scene, build_scene
from .task import BoxObstacle, Camera, ObjectKind, PassageExit, ReferenceKind, Task

__all__ = ["TASK_NAMES", "PAPER_TASKS", "TRANSFER_TASKS", "get_task", "build_scene", "Scene", "Task", "Camera",
           "BoxObstacle", "PassageExit", "ObjectKind", "ReferenceKind", "demo_path", "demo_truth_path"]

_HERE = Path(__file__).resolve().parent


def demo_path(task_name: str) -> Path:
    """``tasks/<paper task>/demo.csv`` for a task (a transfer variant uses its paper task's demo)."""
    t = get_task(task_name)
    return _HERE / t.demo_task / "demo.csv"


def demo_truth_path(task_name: str) -> Path:
    t = get_task(task_name)
    return _HERE / t.demo_task / "demo_truth.json"
