"""The five paper tasks and the three transfer variants of Section 5.3 (Li & Berenson, ISRR 2016).

World: PR2 base_footprint at the origin facing +x, z up. The hub's axle points at the robot (hub z = -x
world, hub y = up); the shelf's x points away from the robot.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from mocap_io.transforms import inv_pose, make_pose, rpy_to_matrix, translation
from .objects import CupDims, HubDims, LugNutDims, ShelfDims, WheelDims
from .task import BoxObstacle, Camera, ObjectKind, PassageExit, ReferenceKind, Task

__all__ = ["TASK_NAMES", "PAPER_TASKS", "TRANSFER_TASKS", "get_task", "HUB", "NUT", "WHEEL", "SHELF", "CUP"]

HUB = HubDims()
NUT = LugNutDims()
WHEEL = WheelDims()
SHELF = ShelfDims()
CUP = CupDims()

PAPER_TASKS = ("unhang_tire", "hang_tire", "remove_nut", "insert_nut", "retrieve_cup")
TRANSFER_TASKS = ("remove_nut_obstacle", "insert_nut_lower_right", "retrieve_cup_obstacle")
TASK_NAMES = PAPER_TASKS + TRANSFER_TASKS

#: hub axes in the world: x = -y_world (robot's right), y = up, z = -x_world (towards the robot)
R_WORLD_HUB = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

NUT_HUB_POS = (0.70, -0.22, 0.70)
TIRE_HUB_POS = (0.62, -0.06, 0.50)
SHELF_POS = (0.66, -0.24, 0.70)

NUT_SEATED_Z = 0.001 + NUT.height / 2  # 1 mm off the mounting face
WHEEL_SEATED_Z = 0.001
CUP_START = (0.06, 0.0, 0.001)


def _pose(p, rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    return make_pose(rpy_to_matrix(np.array(rpy, dtype=float)), np.array(p, dtype=float))


def _camera_pair(T_world_focus: np.ndarray, close_offset=(-0.22, -0.30, 0.14),
                 far_offset=(0.75, -1.65, 0.55)) -> tuple[Camera, Camera]:
    """Overview from the robot's right-front showing robot and scene side by side, and a close-up of the
    passage mouth."""
    f = T_world_focus[:3, 3]
    shoulder = np.array([0.0, -0.19, 0.95])
    target = (f + shoulder) / 2 + [0.05, 0.0, -0.15]
    return (Camera(tuple(target + np.array(far_offset)), tuple(target), fov_deg=48.0),
            Camera(tuple(f + np.array(close_offset)), tuple(f), fov_deg=40.0))


# grasps ------------------------------------------------------------------------------------------------
# nut: the gripper points at the hub along the stud axis (tool x = -z_nut), fingers on the hex flats
T_NUT_TOOL = make_pose(np.column_stack([[0, 0, -1.0], [-1.0, 0, 0], [0, 1.0, 0]]), [0.0, 0.0, 0.010])
# wheel: from above at the top of the tire, fingers on the tire's two side walls (closing along the axle)
T_WHEEL_TOOL = make_pose(np.column_stack([[0, -1.0, 0], [0, 0, 1.0], [-1.0, 0, 0]]),
                         [0.0, 0.222, (WHEEL.ring_z0 + WHEEL.ring_z1) / 2])
# cup: the handle bar, gripper pointing into the shelf
T_CUP_TOOL = make_pose(np.eye(3), [CUP.handle_x, 0.0, (CUP.handle_z0 + CUP.handle_z1) / 2])


def _nut_task(name, desc, start, goal, stud=0, obstacles=(), transfer_of=None, demo="remove_nut", release=False):
    T_world_hub = make_pose(R_WORLD_HUB, NUT_HUB_POS)
    T_world_ref = T_world_hub @ HUB.T_hub_stud(stud)
    seated = translation([0, 0, NUT_SEATED_Z])
    cam, close = _camera_pair(T_world_ref @ seated, close_offset=(-0.17, -0.19, -0.06))
    return Task(name=name, description=desc, demo_task=demo, moving=ObjectKind.LUG_NUT, reference=ReferenceKind.HUB,
                T_world_refbody=T_world_hub, T_refbody_ref=HUB.T_hub_stud(stud), T_ref_start=start, T_ref_goal=goal,
                T_world_base=np.eye(4), torso_height_m=0.20, T_tool_object=inv_pose(T_NUT_TOOL),
                gripper_opening_m=NUT.across_flats + 0.002, camera=cam, close_camera=close,
                passage=PassageExit(2, HUB.stud_length + NUT.height / 2, +1),
                tightest_clearance_m=NUT.radial_clearance(HUB), reference_height_m=NUT_HUB_POS[2],
                obstacles=tuple(obstacles), release_at_goal=release, mocap_moving_name="lug_nut",
                mocap_reference_name="hub", transfer_of=transfer_of, extra={"stud": stud})


def _tire_task(name, desc, start, goal, demo, release=False):
    T_world_hub = make_pose(R_WORLD_HUB, TIRE_HUB_POS)
    cam, close = _camera_pair(T_world_hub, close_offset=(-0.35, -0.55, 0.25))
    return Task(name=name, description=desc, demo_task=demo, moving=ObjectKind.WHEEL, reference=ReferenceKind.HUB,
                T_world_refbody=T_world_hub, T_refbody_ref=np.eye(4), T_ref_start=start, T_ref_goal=goal,
                T_world_base=np.eye(4), torso_height_m=0.30, T_tool_object=inv_pose(T_WHEEL_TOOL),
                gripper_opening_m=WHEEL.ring_z1 - WHEEL.ring_z0 + 0.002, camera=cam, close_camera=close,
                passage=PassageExit(2, HUB.stud_length, +1), tightest_clearance_m=WHEEL.radial_clearance(HUB),
                reference_height_m=TIRE_HUB_POS[2], release_at_goal=release, mocap_moving_name="wheel",
                mocap_reference_name="hub")


def _cup_task(name, desc, start, goal, compartment=0, obstacles=(), transfer_of=None, close_offset=(-0.36, -0.2, 0.17)):
    T_world_shelf = translation(SHELF_POS)
    T_world_ref = T_world_shelf @ SHELF.T_shelf_compartment(compartment)
    cam, close = _camera_pair(T_world_ref @ translation(CUP_START), close_offset=close_offset,
                              far_offset=(-0.95, -1.35, 0.85))
    side = (SHELF.width - 2 * CUP.radius) / 2
    top = SHELF.height - CUP.height - CUP_START[2]
    return Task(name=name, description=desc, demo_task="retrieve_cup", moving=ObjectKind.CUP, reference=ReferenceKind.SHELF,
                T_world_refbody=T_world_shelf, T_refbody_ref=SHELF.T_shelf_compartment(compartment), T_ref_start=start,
                T_ref_goal=goal, T_world_base=np.eye(4), torso_height_m=0.05, T_tool_object=inv_pose(T_CUP_TOOL),
                gripper_opening_m=CUP.handle_bar + 0.003, camera=cam, close_camera=close,
                passage=PassageExit(0, -CUP.radius, -1), tightest_clearance_m=min(side, top, CUP_START[2]),
                reference_height_m=SHELF_POS[2], obstacles=tuple(obstacles), tilt_limit_deg=10.0,
                mocap_moving_name="cup", mocap_reference_name="shelf", transfer_of=transfer_of,
                extra={"compartment": compartment})


NUT_AWAY = _pose([0.07, -0.08, 0.18], [0.25, -0.15, 2.6])
TIRE_AWAY = _pose([0.16, 0.02, 0.16], [0.05, -0.12, 0.1])
CUP_AWAY = _pose([-0.12, -0.10, 0.05], [0.0, 0.0, -0.85])


@lru_cache(maxsize=None)
def _build(name: str) -> Task:
    seated_nut = translation([0, 0, NUT_SEATED_Z])
    seated_wheel = translation([0, 0, WHEEL_SEATED_Z])
    if name == "remove_nut":
        return _nut_task(name, "Pull the lug nut off the top stud (1 mm radial clearance, 45 mm engaged) and "
                         "carry it away.", seated_nut, NUT_AWAY)
    if name == "insert_nut":
        return _nut_task(name, "Thread the lug nut onto the top stud and seat it against the hub.",
                         NUT_AWAY, seated_nut, demo="insert_nut", release=True)
    if name == "insert_nut_lower_right":
        return _nut_task(name, "Transfer: insert the nut onto the lower-right stud; the demo used the top one.",
                         NUT_AWAY, seated_nut, stud=3, demo="insert_nut", transfer_of="insert_nut", release=True)
    if name == "remove_nut_obstacle":
        goal = _pose([-0.10, -0.04, 0.16], [0.25, -0.15, 2.6])  # turned as the demo ended (its pose constraint)
        # a post on the floor under the demonstration's carry region; the old goal pose is inside it
        T_demo_goal = make_pose(R_WORLD_HUB, NUT_HUB_POS) @ HUB.T_hub_stud(0) @ NUT_AWAY
        top = T_demo_goal[2, 3] + 0.02
        c = [T_demo_goal[0, 3], T_demo_goal[1, 3] - 0.01, top / 2]
        obst = BoxObstacle("obstacle", make_pose(np.eye(3), c), (0.03, 0.03, top / 2))
        return _nut_task(name, "Transfer: remove the nut (same start), carry it to a different goal around an "
                         "added obstacle.", seated_nut, goal, obstacles=[obst], transfer_of="remove_nut")
    if name == "unhang_tire":
        return _tire_task(name, "Pull the wheel off the five studs (1.5 mm clearance, 45 mm engaged) and carry "
                          "it away.", seated_wheel, TIRE_AWAY, demo="unhang_tire")
    if name == "hang_tire":
        return _tire_task(name, "Hang the wheel on the hub: lug holes over the five studs, centre bore over the "
                          "pilot, pushed home.", TIRE_AWAY, seated_wheel, demo="hang_tire", release=True)
    if name == "retrieve_cup":
        return _cup_task(name, "Pull the cup out of its shelf compartment (12 mm at the sides, 15 mm above) and "
                         "carry it away upright.", translation(CUP_START), CUP_AWAY)
    if name == "retrieve_cup_obstacle":
        goal = _pose([-0.14, 0.03, 0.07], [0.0, 0.0, -0.4])
        T_world_c1 = translation(SHELF_POS) @ SHELF.T_shelf_compartment(1)
        box_c = T_world_c1 @ translation([-0.13, -0.10, -0.05])
        obst = BoxObstacle("obstacle", box_c, (0.035, 0.035, 0.16))
        return _cup_task(name, "Transfer: retrieve the cup from the other compartment to a different goal past "
                         "an added obstacle.", translation(CUP_START), goal, compartment=1, obstacles=[obst],
                         transfer_of="retrieve_cup", close_offset=(-0.36, 0.24, 0.16))
    raise KeyError(f"unknown task {name!r}; tasks: {', '.join(TASK_NAMES)}")


def get_task(name: str) -> Task:
    """The task by name (see ``TASK_NAMES``)."""
    return _build(name)
