"""Demonstrations as users record them: each case works or stops early with a reason. Every demo here is
made for its case from a committed take (moved, occluded, re-timed) and written as a file again."""
import dataclasses
import logging
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import mocap_io
from mocap_io import RigidBodyTrack, Take, write_motive
from mocap_io.transforms import translation
from pipeline.learning.demonstration import FilterConfig, align, filter_track, load_demonstration, steadiest_point
from pipeline.core.errors import DemonstrationError, LearningError
from pipeline.learning.learn import LearnConfig, _warn_if_pivot_is_off, learn
from tasks import demo_path, get_task, resolve_task, with_demo_endpoints

ROOT = Path(__file__).resolve().parents[3]
FAST = LearnConfig(exploration=dataclasses.replace(LearnConfig().exploration, n_workers=1, n_total_max=40,
                                                   n_feasible_max=20))


def _take(name: str) -> Take:
    return mocap_io.read(demo_path(name))


def _with(take: Take, body: str, **fields) -> Take:
    tr = dataclasses.replace(take.body(body), **fields)
    return dataclasses.replace(take, bodies={**take.bodies, body: tr})


def test_a_demonstration_that_never_enters_the_passage_stops_learning_at_once(tmp_path):
    """A user's peg task whose recorded peg stays 20 cm beside the fixture the whole time: no segment is
    narrow (start and goal come from the demonstration, so nothing else tells)."""
    task = resolve_task(ROOT / "tasks" / "examples" / "peg_in_hole")
    take = mocap_io.read(task.demo.path)
    peg = take.body("PegRig:peg")
    moved = _with(take, "PegRig:peg", positions_m=peg.positions_m + [0.0, 0.0, 0.2])
    f = write_motive(moved, tmp_path / "away.csv")
    demo = load_demonstration(task, f)
    with pytest.raises(LearningError, match=r"no narrow passage in the demonstration: the feasible-sample ratio "
                                            r"of every segment is above 0.95 \(ratios (0.9|1.0)"):
        learn(with_demo_endpoints(task, demo.T_ref_obj), demo, FAST, np.random.default_rng(0))


def test_a_demonstration_that_misses_the_task_s_seated_start_stops_before_exploring(tmp_path):
    """remove_nut with a recording whose nut stays 12 cm out along the stud: the task's start (the nut
    seated on its stud) is nowhere near the demonstration."""
    task = get_task("remove_nut")
    take = _take("remove_nut")
    nut, hub = take.body("lug_nut"), take.body("hub")
    R_ref = Rotation.from_quat(hub.quaternions_xyzw[np.flatnonzero(hub.valid)[0]]).as_matrix()
    axis_world = R_ref @ task.T_refbody_ref[:3, :3] @ [0.0, 0.0, 1.0]  # the stud's axis in the mocap world
    moved = _with(take, "lug_nut", positions_m=nut.positions_m + 0.12 * axis_world)
    f = write_motive(moved, tmp_path / "away.csv")
    demo = load_demonstration(task, f)
    with pytest.raises(DemonstrationError, match=r"never comes within 1[12]\d\.\d mm of the task's start"):
        learn(task, demo, FAST, np.random.default_rng(0))


def test_a_pivot_off_the_mesh_origin_is_caught_before_exploring(tmp_path):
    """The cup's rigid body pivot 15 mm to the side and 10 mm up of the cup's origin."""
    task = get_task("retrieve_cup")
    wrong = dataclasses.replace(task, demo=dataclasses.replace(task.demo, T_body_object=translation([0, 0.015, 0.01])))
    demo = load_demonstration(wrong)
    with pytest.raises(DemonstrationError, match=r"inside the shelf's geometry.*T_body_object"):
        learn(wrong, demo, FAST, np.random.default_rng(0))


def test_a_pivot_beside_the_spin_axis_is_pointed_out_with_its_offset(caplog):
    """The nut spun off its stud, its rigid body's pivot 15 mm beside the nut's axis: the nut does not enter
    the stud (no penetration to see), but its path is a helix; the warning gives the offset to put in the
    task file. The demonstration as recorded gets no such warning."""
    take = _take("remove_nut")
    tr = take.body("lug_nut")
    v = tr.valid
    pos = tr.positions_m.copy()
    pos[v] += Rotation.from_quat(tr.quaternions_xyzw[v]).apply([0.0, 0.015, 0.0])
    off = _with(take, "lug_nut", positions_m=pos)
    task = get_task("remove_nut")
    for t, warned in ((take, False), (off, True)):
        demo = align(t, "lug_nut", "hub")
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="pipeline.learning.learn"):
            _warn_if_pivot_is_off(task, demo.T_ref_obj)
        assert ("pivot is likely not at the object's origin" in caplog.text) == warned, caplog.text
    p, bend, rot = steadiest_point(align(off, "lug_nut", "hub").T_ref_obj)
    assert rot > np.pi and bend < 0.9
    assert p[1] == pytest.approx(-0.015, abs=0.003)  # the object's origin 15 mm the other way in the body


def test_demo_penetration_is_measured_and_kept(tmp_path):
    task = get_task("remove_nut")
    L = learn(task, load_demonstration(task), FAST, np.random.default_rng(0))
    c = L.meta["demo_contact"]
    assert 0 < c["max_penetration_mm"] < 0.5 and c["colliding_share"] < 0.25 and not c["misplaced"]
    assert 0.7 < L.clearance_m * 1000 < 1.0  # the nut's 0.95 mm radial gap, measured on the geometry


def test_heavy_occlusion_is_a_warning_with_the_share_and_the_gap(tmp_path, caplog):
    task = get_task("remove_nut")
    take = _take("remove_nut")
    nut = take.body("lug_nut")
    rng = np.random.default_rng(1)
    valid = nut.valid & (rng.random(len(nut.valid)) < 0.4)
    hidden = _with(take, "lug_nut", valid=valid, positions_m=np.where(valid[:, None], nut.positions_m, np.nan),
                   quaternions_xyzw=np.where(valid[:, None], nut.quaternions_xyzw, np.nan))
    f = write_motive(hidden, tmp_path / "hidden.csv")
    with caplog.at_level(logging.WARNING, logger="pipeline.learning.demonstration"):
        demo = load_demonstration(task, f)
    msg = " ".join(r.getMessage() for r in caplog.records)
    assert "'lug_nut' is tracked in 4" in msg and "longest gap" in msg
    assert 0.3 < demo.tracked_share < 0.5


def test_a_reference_body_never_tracked_is_named_as_such(tmp_path):
    task = get_task("remove_nut")
    take = _take("remove_nut")
    hub = take.body("hub")
    n = len(hub.valid)
    blind = _with(take, "hub", valid=np.zeros(n, bool), positions_m=np.full((n, 3), np.nan),
                  quaternions_xyzw=np.full((n, 4), np.nan))
    f = write_motive(blind, tmp_path / "blind.csv")
    with pytest.raises(DemonstrationError, match=r"the reference body 'hub' is in the file but never tracked"):
        load_demonstration(task, f)


def _turning_track(rate_hz: float, gap_s: tuple, seconds: float = 3.0):
    """A body moving straight at 5 cm/s and turning at 90 deg/s about a tilted axis, with one gap."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    axis = np.array([0.2, 0.3, 1.0]) / np.linalg.norm([0.2, 0.3, 1.0])
    R = Rotation.from_rotvec(np.outer(np.radians(90.0) * t, axis))
    P = np.c_[0.05 * t, 0.01 * t, 0.3 + 0 * t]
    valid = ~((t >= gap_s[0]) & (t < gap_s[1]))
    Q = R.as_quat()
    return t, R, P, RigidBodyTrack("b", np.arange(len(t)), t, np.where(valid[:, None], P, np.nan),
                                   np.where(valid[:, None], Q, np.nan), valid, np.full(len(t), np.nan))


def test_orientation_in_a_long_gap_follows_the_geodesic_at_240_hz():
    """0.45 s without the body at 240 Hz: orientation interpolated on SO(3), no hold-then-jump."""
    t, R, P, tr = _turning_track(240.0, (1.2, 1.65))
    ts, T = filter_track(tr, FilterConfig())
    Rs = Rotation.from_matrix(T[:, :3, :3])
    step = np.degrees((Rs[:-1].inv() * Rs[1:]).magnitude())
    assert step.max() < 1.0  # 90 deg/s is 0.375 deg a frame
    i = np.searchsorted(t, ts)
    err = np.degrees((R[i].inv() * Rs).magnitude())
    assert err.max() < 1.5


def test_position_in_a_gap_in_the_passage_stays_on_the_line():
    """A 0.3 s gap while the object moves straight: no sideways drift beyond a tenth of a millimetre."""
    t, R, P, tr = _turning_track(120.0, (1.0, 1.3))
    ts, T = filter_track(tr, FilterConfig())
    i = np.searchsorted(t, ts)
    side = np.linalg.norm(T[:, :3, 3] - P[i], axis=1)
    assert side.max() < 1e-4


def test_filter_windows_are_seconds_not_frames():
    cfg = FilterConfig()
    assert cfg.frames(cfg.chart_s, 1 / 120) == 61 and cfg.frames(cfg.chart_s, 1 / 240) == 121
    assert cfg.frames(cfg.outlier_window_s, 1 / 120) == 9 and cfg.frames(cfg.outlier_window_s, 1 / 240) == 19


def test_a_pivot_20_mm_off_that_misses_the_seated_start_is_caught():
    """The nut's rigid body pivot 20 mm off the nut's origin: the recorded nut slides beside the stud (in
    free space, so no penetration tells), and never comes near the task's seated start."""
    task = get_task("remove_nut")
    wrong = dataclasses.replace(task, demo=dataclasses.replace(task.demo, T_body_object=translation([0.02, 0, 0])))
    demo = load_demonstration(wrong)
    with pytest.raises(DemonstrationError, match=r"never comes within (19|20)\.\d mm of the task's start, which sits in a "
                                                 r"narrow place.*T_body_object"):
        learn(wrong, demo, FAST, np.random.default_rng(0))


def test_the_nut_spun_off_its_stud_gives_guiding_tsrs_that_meet(learned_dir):
    """The remove_nut demonstration turns the nut 2.5 turns while it comes off: in its learned constraints
    (learned here, seed 0) every pair of adjacent guiding TSRs holds a demonstrated
    hand-over pose, in rotation as well as translation."""
    from pipeline.learning.learn import load_learned
    L = load_learned(learned_dir("remove_nut") / "remove_nut" / "learned.json")
    pairs = [(a, b) for a, b in zip(L.guiding_ref[:-1], L.guiding_ref[1:]) if a[1] is not None and b[1] is not None]
    assert pairs
    for ((s0, e0), a), ((s1, _), b) in pairs:
        assert any(a.contains(T, tol=1e-5) and b.contains(T, tol=1e-5) for T in L.T_ref_obj[[e0 - 1, s1]])


def test_a_goal_turned_about_the_stud_is_still_reached(learned_dir):
    """insert_nut learned from a demonstration that left the nut seated at one angle (its last guiding TSR
    bounded in yaw there), with the goal turned 0.6 rad from it: the nut is free to spin on the stud, so the
    last TSR is widened to hold the goal instead of planning to the time limit."""
    from pipeline.core.bullet import pb
    from pipeline.learning.learn import load_learned
    from pipeline.plan_stage import problem_for_task
    from pipeline.core.tsr import TSR
    from tasks import build_scene
    from mocap_io.transforms import axis_angle_matrix, make_pose
    task = get_task("insert_nut")
    L = load_learned(learned_dir("insert_nut") / "insert_nut" / "learned.json")
    (seg, last) = L.guiding_ref[-1]
    B = last.Bw.copy()
    B[5] = [-0.1, 0.1]  # as if the demonstration had held the nut's yaw at the end
    L = dataclasses.replace(L, guiding_ref=L.guiding_ref[:-1] + ((seg, TSR(last.T0_w, last.Tw_e, B)),))
    T_goal = task.T_ref_goal @ make_pose(axis_angle_matrix([0, 0, 1], 0.6))  # the arm reaches a 0.6 rad turn
    turned = dataclasses.replace(task, T_ref_goal=T_goal)
    assert not L.guiding_ref[-1][1].in_frame(task.T_world_ref).contains(turned.T_world_goal)
    c = pb.connect(pb.DIRECT)
    try:
        prob = problem_for_task(turned, build_scene(turned, c, with_robot=True), L, np.random.default_rng(0))
    finally:
        pb.disconnect(c)
    assert prob.guiding[-1].contains(turned.T_world_goal, tol=1e-5)
