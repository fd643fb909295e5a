"""Find a base pose for a robot on a task: one from which the start and goal are reached, collision-free,
holding the object, and the planner solves the task with the learned constraints in every trial. Prints
the task file table; ``--write`` puts it into the task file (replacing that robot's table if there is
one)."""
from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from mocap_io.atomic import atomic_write_text
from pipeline.core.toml_io import edit_toml, pose_text, toml_item
from pipeline.learning.cache import learned_for_task
from pipeline.core.errors import InputError, PipelineError
from robots.robot_file import resolve_robot
from tasks import TASK_NAMES, RobotPlacement, resolve_task, with_demo_endpoints
from pipeline.placement import PlacementConfig, place_robot


def placement_table(T: np.ndarray, robot_file: str = "", T_tool_object: np.ndarray | None = None,
                    opening_m: float | None = None) -> dict:
    """The task file's ``[robots.<name>]`` table: the base (and the robot file, and its own grasp and
    opening)."""
    table = {"file": robot_file} if robot_file else {}
    table["base"] = toml_item(pose_text(T, digits=4))
    if T_tool_object is not None:
        table["T_tool_object"] = toml_item(pose_text(T_tool_object, digits=4))
    if opening_m is not None:
        table["opening_m"] = float(opening_m)
    return table


def placement_text(name: str, table: dict) -> str:
    """``table`` as the lines it takes in a task file."""
    return edit_toml("", {f"robots.{name}": table}).strip()


def write_placement(task_file: Path, name: str, table: dict) -> None:
    """Put ``table`` into the task file: replace the existing ``[robots.<name>]`` table or add it; every other
    line, comments included, stays."""
    atomic_write_text(task_file, edit_toml(task_file.read_text(encoding="utf-8"), {f"robots.{name}": table}))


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
    table = placement_table(res.T_world_base, ref, t.robot.T_tool_object, t.robot.opening_m)
    print(f"chosen (comfort {res.comfort:.2f}, median planning time {res.median_plan_s:.2f} s):\n\n"
          f"{placement_text(spec.name, table)}")
    if a.write:
        if task.source is None:
            print("error: the task has no task file to write", file=sys.stderr)
            return 2
        write_placement(Path(task.source), spec.name, table)
        print(f"wrote [robots.{spec.name}] into {task.source}")
    return 0
