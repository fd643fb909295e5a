"""The physics run (:mod:`pipeline.execution`): the release physics, the verdict on penetration, compliance
against a model error, independence from what ran before, and a clean stop on a jam."""
import numpy as np
import pybullet as pb
import pytest

from pipeline.execution.retiming import Trajectory


def hold_at_goal(task, duration_s=0.3) -> Trajectory:
    """A trajectory that holds the arm at a goal configuration of the task."""
    from tasks import build_scene
    from tasks.reach import start_goal_configurations

    c = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, c, with_robot=True)
        q_goal = start_goal_configurations(scene, np.random.default_rng(0), 1)["goal"][0]
    finally:
        pb.disconnect(c)
    t = np.arange(0, duration_s, 1e-3)
    q = np.repeat(q_goal[None], len(t), axis=0)
    z = np.zeros_like(q)
    return Trajectory(t, q, z, z, "hold", np.ones(7), np.ones(7), sample_hz=1000.0)


def test_released_nut_stays_on_its_stud():
    """Insert-nut's last moment: the arm holds the nut seated on the stud, opens and lets go; under gravity
    no point of the nut may end more than 5 mm from where it was put."""
    from pipeline.execution import ExecConfig, execute
    from tasks import get_task

    task = get_task("insert_nut")
    rep = execute(task, hold_at_goal(task), ExecConfig(video=False, settle_s=0.2, release_settle_s=1.0))
    m = rep.metrics
    assert m.released and m.rest_error_mm is not None
    assert m.rest_error_mm < 5.0 and m.rest_error_mm <= m.rest_displacement_mm < 5.0, m
    assert rep.success, rep.reason


def test_a_nut_released_in_free_air_falls_and_fails():
    """The same release at the start pose of remove-nut's goal (in the air): the rest check must fail."""
    from dataclasses import replace

    from pipeline.execution import ExecConfig, execute
    from tasks import get_task

    task = get_task("remove_nut")
    rep = execute(replace(task, release_at_goal=True), hold_at_goal(task),
                  ExecConfig(video=False, settle_s=0.2, release_settle_s=0.6))
    assert not rep.success and "after release" in rep.reason


def test_a_run_that_penetrates_more_than_0_3_mm_is_never_a_success():
    from pipeline.execution import ExecConfig, ExecutionMetrics
    from pipeline.execution.verdict import verdict as _verdict
    from tasks import get_task

    task = get_task("remove_nut")
    ok = dict(trajectory_s=1.0, simulated_s=1.5, wall_s=1.0, physics_hz=240.0, max_tracking_error_rad=0.001,
              goal_error_mm=0.01, goal_error_deg=0.0, max_penetration_mm=0.29, arm_scene_contact_steps=0,
              arm_scene_contact_steps_after_release=0, max_arm_penetration_mm=0.0, penetration_mm_by_phase={},
              max_contact_force_n_by_phase={}, contacts={}, released=False, held_joints=0)
    assert _verdict(task, ExecConfig(), ExecutionMetrics(**ok)) == []
    why = _verdict(task, ExecConfig(), ExecutionMetrics(**{**ok, "max_penetration_mm": 0.31}))
    assert why == ["the object penetrated the scene 0.31 mm (more than 0.3 mm)"]


@pytest.fixture(scope="module")
def insert_nut_trajectory(learned_dir):
    from pipeline.benchmarks.planning import learned_in, planned_trajectory
    from tasks import get_task

    task = get_task("insert_nut")
    return task, planned_trajectory(task, learned_in(task, learned_dir("insert_nut")), seed=0)


def test_compliance_takes_up_a_model_error_that_a_stiff_arm_cannot(insert_nut_trajectory):
    """The hub 1.5 mm off its model, sideways to the stud (more than the nut's 0.95 mm clearance): the stiff
    arm fails, the compliant one puts the nut on the stud, with the goal measured where the hub really is.
    (At 1 mm, the stiff arm's own give gets the nut of this plan on.)"""
    from pipeline.execution.compliance import ComplianceConfig
    from pipeline.execution import ExecConfig, execute

    task, traj = insert_nut_trajectory
    E = tuple(map(tuple, np.array([[1, 0, 0, 0.0015], [0, 1, 0, 0.0], [0, 0, 1, 0], [0, 0, 0, 1.0]])))
    stiff = execute(task, traj, ExecConfig(video=False, T_refbody_error=E, compliance=ComplianceConfig(enabled=False)))
    soft = execute(task, traj, ExecConfig(video=False, T_refbody_error=E))
    assert not stiff.success
    assert soft.success, soft.reason
    m = soft.metrics
    assert m.compliance_offset_mm > 0.1 and m.max_penetration_mm <= 0.3 and m.goal_error_mm < 2.0


def test_execution_does_not_depend_on_what_ran_before_it_in_the_process():
    """Bullet's contact breaking threshold is a global of the library: a scene built earlier in the process
    (planning's 0.1 mm, or a fresh process's 2 cm) must not change an execution."""
    from pipeline.execution import ExecConfig, execute
    from tasks import get_task

    task = get_task("insert_nut")
    traj = hold_at_goal(task)
    cfg = ExecConfig(video=False, settle_s=0.2, release_settle_s=0.6)
    out = []
    for threshold in (0.02, 1e-4):
        c = pb.connect(pb.DIRECT)
        pb.setPhysicsEngineParameter(contactBreakingThreshold=threshold, physicsClientId=c)
        pb.disconnect(c)
        m = execute(task, traj, cfg).metrics
        out.append((m.max_penetration_mm, m.rest_error_mm, m.rest_error_deg))
    assert out[0] == out[1]


def test_a_hub_far_off_its_model_jams_and_the_arm_stops_cleanly(insert_nut_trajectory):
    """The hub 4 mm off sideways (four times the nut's clearance): the nut meets the hub's face, the jam
    stops the arm well before the goal and it backs off, with no penetration past the 0.3 mm bound."""
    from pipeline.execution import ExecConfig, execute

    task, traj = insert_nut_trajectory
    E = tuple(map(tuple, np.array([[1, 0, 0, 0.0], [0, 1, 0, 0.004], [0, 0, 1, 0], [0, 0, 0, 1.0]])))
    ex = execute(task, traj, ExecConfig(video=False, T_refbody_error=E))
    m = ex.metrics
    assert not ex.success and m.jam and "the arm stopped" in m.jam
    assert m.max_penetration_mm <= 0.3
    assert m.goal_error_mm > 10.0  # stopped where it met the hub, not forced on
