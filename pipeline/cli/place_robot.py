"""Find a base pose for a robot on a task: one from which the start and goal are reached, collision-free,
holding the object, and the planner solves the task with the learned constraints in every trial. Prints
the task file table; ``--write`` puts it into the task file (replacing that robot's table if there is
one)."""
from __future__ import annotations

import argparse
import logging
import re
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from mocap_io.transforms import matrix_to_rpy
from pipeline.cache import learned_for_task
from pipeline.errors import InputError, PipelineError
from robots.robot_file import resolve_robot
from tasks import TASK_NAMES, RobotPlacement, resolve_task, with_demo_endpoints
from pipeline.placement import PlacementConfig, place_robot


def _pose_text(T: np.ndarray) -> str:
    p = ", ".join(f"{v:.4f}" for v in T[:3, 3])
    r = ", ".join(f"{v:.2f}" for v in np.degrees(matrix_to_rpy(T[:3, :3])))
    return f"{{ xyz_m = [{p}], rpy_deg = [{r}] }}"


def placement_table(name: str, T: np.ndarray, robot_file: str = "", T_tool_object: np.ndarray | None = None) -> str:
    """The task file's ``[robots.<name>]`` table: the base (and the robot file, and its own grasp)."""
    extra = f'file = "{robot_file}"\n' if robot_file else ""
    grasp = "" if T_tool_object is None else f"T_tool_object = {_pose_text(T_tool_object)}\n"
    return f"[robots.{name}]\n{extra}base = {_pose_text(T)}\n{grasp}"


def write_placement(task_file: Path, name: str, table: str) -> None:
    """Put ``table`` into the task file: replace the existing ``[robots.<name>]`` table or append it."""
    text = task_file.read_text()
    pat = re.compile(r"^\[robots\." + re.escape(name) + r"\]\n(?:(?!^\[).*\n?)*", re.M)
    if pat.search(text):
        text = pat.sub(table + "\n", text, count=1)
    else:
        text = text.rstrip("\n") + "\n\n" + table
    atomic_write_text(task_file, text)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lfd-place-robot", description=__doc__)
    ap.add_argument("task", metavar="TASK", help=f"a task file or a built-in task: {', '.join(TASK_NAMES)}")
    ap.add_argument("--robot", required=True, help="a built-in robot's name or a robot file")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--write", action="store_true", help="write the table into the task file")
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        task = resolve_task(a.task)
        spec = resolve_robot(a.robot)
        ref = "" if a.robot == spec.name else str(Path(a.robot).resolve())
        learned = learned_for_task(task).constraints
        task = with_demo_endpoints(task, learned.T_ref_obj)
        try:  # a robot the task places already keeps its own grasp and held joints
            t = task.for_robot(spec.name)
        except InputError:
            t = replace(task, robot=RobotPlacement(spec.name, np.eye(4), {}, ref))
        print(f"{task.name}: searching a base for {spec.name} ...", flush=True)
        res = place_robot(t, learned, np.random.default_rng(a.seed), PlacementConfig(), say=print)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except PipelineError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if res is None:
        print(f"error: {task.name}: no base pose in the search reaches the start, the passage and the goal for "
              f"{spec.name}", file=sys.stderr)
        return 1
    table = placement_table(spec.name, res.T_world_base, ref, t.robot.T_tool_object)
    print(f"chosen (comfort {res.comfort:.2f}, median planning time {res.median_plan_s:.2f} s):\n\n{table}")
    if a.write:
        if task.source is None:
            print("error: the task has no task file to write", file=sys.stderr)
            return 2
        write_placement(Path(task.source), spec.name, table)
        print(f"wrote [robots.{spec.name}] into {task.source}")
    return 0
