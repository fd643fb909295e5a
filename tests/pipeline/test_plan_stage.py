"""Planning on the PR2 with committed learned constraints (headless PyBullet)."""
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[1] / "data" / "learned"


def test_a_goal_in_the_corner_of_its_guiding_box_is_left_through_the_margin(client):
    """hang_tire learned with seed 1 (``scripts/learn.py hang_tire --seed 1``): its last guiding box, the
    box of the demonstrated positions in an RVD frame the motion crosses diagonally, leaves the goal pose
    0.3 mm of room on two sides; planning seeds 0-3 all failed at 60 s there before the planner widened
    the guiding TSRs by ``CBiRRTConfig.guiding_margin_m``."""
    from pipeline.learning.guiding import frame_coordinates
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, object_pose
    from pipeline.plan_stage import plan_task, problem_for_task
    from tasks import build_scene, get_task

    task = get_task("hang_tire")
    learned = load_learned(DATA / "hang_tire_seed1.json")
    scene = build_scene(task, client, with_robot=True)
    prob = problem_for_task(task, scene, learned, np.random.default_rng(1))
    last = prob.guiding[-1]
    x = frame_coordinates(object_pose(prob, prob.q_goals[0])[None], last.T0_w[:3, :3], last.T0_w[:3, 3])[0, :3]
    B = np.asarray(last.Bw)[:3]
    room = np.minimum(x - B[:, 0], B[:, 1] - x)
    assert np.sort(room)[1] < 5e-4  # the premise: the goal is in a corner of the learned box

    res = plan_task(task, learned, cfg=replace(CBiRRTConfig(), timeout_s=60.0), seed=1, scene=scene).result
    assert res.status == "success", res.reason
    assert res.stats["validation"]["ok"]


def test_the_race_returns_the_first_validated_path(learned_dir):
    """Section 6's race on remove_nut (no hard requirement, so both entrants run): the winner's path is
    validated again in the parent, and the result names the entrants and the winner."""
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus
    from pipeline.plan_stage import RACE_ENTRANTS, plan_task
    from tasks import get_task

    learned = load_learned(learned_dir("remove_nut") / "remove_nut" / "learned.json")
    tp = plan_task(get_task("remove_nut"), learned, "race", replace(CBiRRTConfig(), timeout_s=60.0), seed=0)
    res = tp.result
    assert res.status is PlanStatus.SUCCESS, res.reason
    assert res.method == "race" and res.stats["entrants"] == [str(m) for m in RACE_ENTRANTS]
    assert res.stats["winner"] in res.stats["entrants"] and res.stats["validation"]["ok"]
    assert np.allclose(res.path[0], tp.problem.q_start)


def test_the_race_on_a_task_with_a_hard_requirement_runs_only_the_pose_keeping_entrant(learned_dir):
    """On the cup, plain CBiRRT may tilt it: the race starts only the entrant that keeps the pose constraint."""
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus
    from pipeline.plan_stage import plan_task
    from tasks import get_task

    learned = load_learned(learned_dir("retrieve_cup") / "retrieve_cup" / "learned.json")
    res = plan_task(get_task("retrieve_cup"), learned, "race", replace(CBiRRTConfig(), timeout_s=60.0), seed=0).result
    assert res.status is PlanStatus.SUCCESS, res.reason
    assert res.stats["entrants"] == ["cbirrt-guiding-pose"] and res.stats["winner"] == "cbirrt-guiding-pose"


def test_a_goal_outside_the_last_guiding_tsr_widens_it_and_a_tilted_one_is_refused():
    """A nut left seated at another angle about its stud: the last TSR is widened to hold the goal; a goal
    tilted beyond the pose constraint stops planning at once, naming the dimension and the amount."""
    from types import SimpleNamespace

    from mocap_io.transforms import make_pose, rpy_to_matrix
    from pipeline.plan_stage import _reach_ends
    from pipeline.core.tsr import TSR
    last = TSR(np.eye(4), np.eye(4), np.array([[-0.001, 0.001]] * 3 + [[-0.02, 0.02]] * 2 + [[-0.1, 0.1]]))
    upright = TSR(np.eye(4), np.eye(4), np.array([[-np.inf, np.inf]] * 3 + [[-0.1, 0.1]] * 2 + [[-np.inf, np.inf]]))
    goal = make_pose(rpy_to_matrix(np.array([0.0, 0.0, np.pi / 2])), [0, 0, 0])
    task = SimpleNamespace(name="t", T_world_start=np.eye(4), T_world_goal=goal, tilt_limit_deg=None)
    (first, widened), why = _reach_ends(task, (None, last), (upright,))
    assert first is None and widened.contains(goal) and not last.contains(goal) and why == ""
    tilted = SimpleNamespace(name="t", T_world_start=np.eye(4), tilt_limit_deg=None,
                             T_world_goal=make_pose(rpy_to_matrix(np.array([0.3, 0.0, 0.0])), [0, 0, 0]))
    _, why = _reach_ends(tilted, (None, last), (upright,))
    assert re.search(r"goal pose violates the learned pose constraint by 11.46 deg \(roll\).*--pose-constraint "
                     r"passage.*off.*--method race", why), why


def test_a_start_resting_in_contact_is_moved_out_and_one_deep_inside_is_refused(client):
    """A demonstration's first pose with the cup 0.2 mm into the shelf board: moved just out of it and
    planned from there; 5 mm into it: refused at once with the depth."""
    from mocap_io.transforms import translation
    from pipeline.core.errors import PlanningError
    from pipeline.plan_stage import settled_task
    from tasks import build_scene, get_task
    task = get_task("retrieve_cup")
    sunk = replace(task, T_ref_start=translation([0, 0, -0.0012]) @ task.T_ref_start)
    scene = build_scene(sunk, client)
    assert scene.object_penetration(sunk.T_world_start) > 1e-4
    out = settled_task(sunk, scene)
    assert scene.object_penetration(out.T_world_start) <= scene.penetration_tol_m
    assert np.linalg.norm(out.T_ref_start[:3, 3] - sunk.T_ref_start[:3, 3]) < 0.0005
    deep = replace(task, T_ref_start=translation([0, 0, -0.006]) @ task.T_ref_start)
    with pytest.raises(PlanningError, match=r"the object at its start pose is [0-9.]+ mm inside the scene"):
        settled_task(deep, scene)


def test_the_race_races_when_the_goal_violates_the_pose_constraint(learned_dir):
    """The paper's Section 6 remedy where it is needed: a goal tilted 30 deg, outside the pose constraint
    remove_nut learned (roll and pitch bounded). The default method refuses at once and names the race; the
    race runs anyway, its constrained entrant fails with that reason, and the conventional entrant's path
    (not kept to the constraint, validated) is the result."""
    from mocap_io.transforms import make_pose, rpy_to_matrix
    from pipeline.core.errors import PlanningError
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus
    from pipeline.plan_stage import plan_task
    from tasks import get_task

    learned = load_learned(learned_dir("remove_nut") / "remove_nut" / "learned.json")
    task = get_task("remove_nut")
    start = task.T_ref_goal  # in free space, beside the hub: the conventional planner needs no passage
    goal = make_pose(rpy_to_matrix(np.radians([30.0, 0.0, 0.0])) @ start[:3, :3], start[:3, 3] + [0.0, 0.05, 0.05])
    task = replace(task, T_ref_start=start, T_ref_goal=goal)
    cfg = replace(CBiRRTConfig(), timeout_s=60.0)
    with pytest.raises(PlanningError, match="violates the learned pose constraint.*--method race"):
        plan_task(task, learned, "cbirrt-guiding-pose", cfg, seed=0)
    res = plan_task(task, learned, "race", cfg, seed=0).result
    assert res.status is PlanStatus.SUCCESS, res.reason
    assert res.stats["winner"] in ("cbirrt", "cbirrt-guiding") and res.stats["validation"]["ok"]
    assert "violates the learned pose constraint" in res.stats["others"]["cbirrt-guiding-pose"]
    assert not learned.pose_constraint_world.contains(task.T_world_goal, tol=1e-3)


def _spun_goal(task, deg: float):
    """``task`` with its goal turned by ``deg`` about the object's own z axis (the wheel's axle)."""
    from mocap_io.transforms import rpy_to_matrix
    G = task.T_ref_goal.copy()
    G[:3, :3] = G[:3, :3] @ rpy_to_matrix(np.radians([0.0, 0.0, deg]))
    return replace(task, T_ref_goal=G)


@pytest.mark.parametrize("deg", [60.0, -45.0])
def test_the_passage_scope_sets_a_wheel_down_spun_keeping_the_constraint_in_the_passage(learned_dir, deg):
    """unhang_tire with its goal turned about the axle (both ways): the task scope refuses it naming the
    scopes; the passage scope plans a validated path whose guided legs keep the pose constraint and whose
    free leg turns the wheel to the goal, which lies outside it."""
    from pipeline.core.errors import PlanningError
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus
    from pipeline.plan_stage import plan_task
    from tasks import get_task

    learned = load_learned(learned_dir("unhang_tire") / "unhang_tire" / "learned.json")
    task = _spun_goal(get_task("unhang_tire"), deg)
    pose = learned.pose_constraint_world
    assert not pose.contains(task.T_world_goal, tol=1e-3)
    cfg = replace(CBiRRTConfig(), timeout_s=60.0)
    with pytest.raises(PlanningError, match="--pose-constraint passage"):
        plan_task(task, learned, "cbirrt-guiding-pose", cfg, seed=0)
    tp = plan_task(task, learned, "cbirrt-guiding-pose", cfg, seed=0, pose_scope="passage")
    res = tp.result
    assert res.status is PlanStatus.SUCCESS and res.stats["validation"]["ok"], res.reason
    keeps = [any(c is pose for c in e) for e in res.edge_constraints]
    assert keeps[0] and not keeps[-1]  # the passage at the start keeps it, the way to the spun goal does not
    assert all(keeps[:keeps.index(False)]) and not any(keeps[keeps.index(False):])


def test_the_cup_stays_upright_under_every_scope(learned_dir):
    """retrieve_cup under the passage and off scopes: the learned constraint is dropped outside the passage
    (or everywhere) but the task's 10 deg tilt limit holds on every waypoint and in between."""
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus, object_pose
    from pipeline.plan_stage import plan_task
    from tasks import get_task

    learned = load_learned(learned_dir("retrieve_cup") / "retrieve_cup" / "learned.json")
    task = get_task("retrieve_cup")
    for scope in ("passage", "off"):
        tp = plan_task(task, learned, "cbirrt-guiding-pose", replace(CBiRRTConfig(), timeout_s=60.0), seed=1,
                       pose_scope=scope)
        res = tp.result
        assert res.status is PlanStatus.SUCCESS, (scope, res.reason)
        P = res.path
        dense = np.concatenate([P[k] + np.linspace(0, 1, 20)[:, None] * (P[k + 1] - P[k]) for k in range(len(P) - 1)])
        tilt = [np.degrees(np.arccos(np.clip(object_pose(tp.problem, q)[2, 2], -1, 1))) for q in dense]
        assert max(tilt) <= task.tilt_limit_deg, (scope, max(tilt))


def test_a_grasp_whose_fingers_enter_the_object_is_refused_with_the_depth(learned_dir):
    """retrieve_cup_obstacle's Panda grasp, a quarter turn about the approach, closed to the PR2's 15 mm:
    both fingers 14.75 mm inside the cup's handle, refused naming the key and the depth. With its own 70 mm
    opening (the shipped file) the fingers pinch the handle from outside and the task plans."""
    from pipeline.core.errors import TaskFileError
    from pipeline.learning.learn import load_learned
    from pipeline.planning import CBiRRTConfig, PlanStatus
    from pipeline.plan_stage import plan_task
    from tasks import get_task, with_demo_endpoints

    learned = load_learned(learned_dir("retrieve_cup") / "retrieve_cup" / "learned.json")
    task = with_demo_endpoints(get_task("retrieve_cup_obstacle").for_robot("panda"), learned.T_ref_obj)
    assert task.gripper_opening_m == pytest.approx(0.070) and task.robot.opening_m == pytest.approx(0.070)
    closed = replace(task, gripper_opening_m=0.015)
    with pytest.raises(TaskFileError, match=r"\[robots.panda\] T_tool_object: the grasp puts panda/panda_(left|right)finger "
                                            r"14\.7\d mm inside the cup"):
        plan_task(closed, learned, cfg=replace(CBiRRTConfig(), timeout_s=30.0), seed=0)
    res = plan_task(task, learned, cfg=replace(CBiRRTConfig(), timeout_s=30.0), seed=0).result
    assert res.status is PlanStatus.SUCCESS, res.reason
