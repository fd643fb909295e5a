"""Learning (Sections 4.1-4.4) on reduced settings; the full-size numbers come from scripts/bench_learning.py."""
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mocap_io.transforms import make_pose
from pipeline.learning.demonstration import AlignConfig, load_demonstration
from pipeline.learning.guiding import GuidingConfig, guiding_tsr
from pipeline.learning.learn import LearnConfig, learn, load_learned
from pipeline.learning.pose_constraint import RVDConfig, learn_pose_constraint
from tasks import demo_truth_path, get_task

ROOT = Path(__file__).resolve().parents[3]
FAST = LearnConfig(exploration=replace(LearnConfig().exploration, n_total_max=40, n_feasible_max=20, n_workers=1),
                   rvd=RVDConfig(max_failures=150))


def test_rvd_finds_the_frame_of_a_single_axis_rotation():
    """Orientations that turn about one tilted axis by 60 deg: in the right frame only yaw varies, and it
    exceeds alpha, so the constraint bounds roll and pitch tightly and leaves yaw free."""
    axis_frame = Rotation.from_euler("xyz", [0.7, -0.4, 0.3]).as_matrix()
    R = np.array([axis_frame @ Rotation.from_euler("z", a).as_matrix() for a in np.linspace(0, np.radians(60), 80)])
    t = learn_pose_constraint(R, np.random.default_rng(0))
    B = t.Bw[3:]
    assert np.isinf(B[2]).all()  # the turning axis: unbounded
    assert np.all(np.isfinite(B[:2])) and np.all(B[:2, 1] - B[:2, 0] < np.radians(3))
    assert all(t.contains(make_pose(Ri)) for Ri in R)


def test_guiding_tsr_contains_its_core_and_stays_near_it():
    rng = np.random.default_rng(1)
    core = np.array([make_pose(np.eye(3), [0, 0, z]) for z in np.linspace(0, 0.04, 30)])  # along a stud
    conn = np.array([make_pose(np.eye(3), [rng.uniform(-5e-4, 5e-4), rng.uniform(-5e-4, 5e-4), rng.uniform(0, 0.04)])
                     for _ in range(50)])
    far = np.array([make_pose(np.eye(3), [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(0, 0.04)])
                    for _ in range(400)])
    tsr = guiding_tsr(core, conn, np.concatenate([conn, far]), rng, GuidingConfig(rvd=RVDConfig(max_failures=100)))
    assert all(tsr.contains(T, 1e-6) for T in core)
    assert tsr.contains(make_pose(np.eye(3), [3e-4, 0, 0.02]), 1e-6)
    assert not tsr.contains(make_pose(np.eye(3), [0.005, 0, 0.02]), 1e-6)  # the infeasible surroundings


def test_guiding_tsr_keeps_a_rotation_bound_when_samples_lie_on_both_sides_of_the_core():
    """Core orientations turned 0..0.1 rad about one axis, feasible samples a little beyond either end
    (-0.05 and 0.15 rad): the TSR's range about that axis is about 0.2 rad, not the whole circle, in
    whatever frame RVD picks (the unwrapping of the angles must not send the samples below the core's
    arc round to the top)."""
    from scipy.spatial.transform import Rotation as Rot

    rng = np.random.default_rng(2)
    axis = Rot.from_euler("xyz", [0.4, -0.3, 1.0]).as_matrix()
    rot = lambda a: axis @ Rot.from_euler("x", a).as_matrix() @ axis.T  # noqa: E731
    core = np.array([make_pose(rot(a), [0, 0, 0.001 * k]) for k, a in enumerate(np.linspace(0.0, 0.1, 20))])
    conn = np.array([make_pose(rot(a), [0, 0, 0.01]) for a in rng.uniform(-0.05, 0.15, 60)])
    tsr = guiding_tsr(core, conn, conn, rng, GuidingConfig(rvd=RVDConfig(max_failures=100)))
    widths = tsr.Bw[3:, 1] - tsr.Bw[3:, 0]
    assert np.all(np.isfinite(widths)) and widths.max() < 0.5, tsr.Bw
    assert all(tsr.contains(T, 1e-6) for T in core)
    assert all(tsr.contains(T, 1e-6) for T in conn)


@pytest.fixture(scope="module")
def nut_demo():
    return load_demonstration(get_task("remove_nut"), acfg=AlignConfig(n_poses=80))


def test_learn_is_reproducible_and_independent_of_the_worker_count(nut_demo):
    task = get_task("remove_nut")
    a = learn(task, nut_demo, FAST, np.random.default_rng(5))
    two = replace(FAST.exploration, n_workers=2, helper_min_work_s=0.0)  # a helper however short the work
    b = learn(task, nut_demo, replace(FAST, exploration=two), np.random.default_rng(5))
    assert a.meta["exploration_processes"] == 1 and b.meta["exploration_processes"] == 2
    assert np.array_equal(a.ratios, b.ratios) and a.segments == b.segments
    assert np.allclose(a.pose_constraint_world.Bw, b.pose_constraint_world.Bw, equal_nan=True)


def test_learn_segments_the_passage_and_round_trips_json(nut_demo, tmp_path):
    task = get_task("remove_nut")
    L = learn(task, nut_demo, FAST, np.random.default_rng(0))
    passage = json.loads(demo_truth_path("remove_nut").read_text())["passage_time_s"]
    dur = L.times_s[-1] - L.times_s[0]
    bounds = [L.times_s[s] for s, _ in L.segments[1:]]
    assert min(abs(b - passage) for b in bounds) < 0.1 * dur
    assert L.guiding_ref[-1][1] is None  # carrying the nut away: free space
    first = L.guiding_ref[0][1]
    assert first is not None
    # in the passage the TSR keeps the nut on the stud: a few mm sideways (the radial gap is 1 mm; connected
    # samples near the mouth, where the nut is partly off, widen it), tens of mm along
    ext = first.Bw[:3, 1] - first.Bw[:3, 0]
    assert sorted(ext)[1] < 0.006 and max(ext) > 0.03
    # the nut's yaw (turning on the stud) is free, its tilt is bounded
    B = L.pose_constraint_world.Bw[3:]
    assert np.isinf(B).any() and np.isfinite(B).sum() == 4
    p = L.save(tmp_path / "learned.json")
    d = json.loads(p.read_text())
    assert set(d) >= {"pose_constraint_world", "segments", "ratios", "smoothed", "staircase", "guiding_ref", "times_s",
                      "timings_s"}
    assert d["pose_constraint_world"]["Bw"][0] == [None, None] and d["guiding_ref"][-1]["tsr"] is None
    L2 = load_learned(p)
    assert L2.segments == L.segments and np.allclose(L2.ratios, L.ratios)


def test_cup_pose_constraint_keeps_it_upright():
    task = get_task("retrieve_cup")
    d = load_demonstration(task, acfg=AlignConfig(n_poses=80))
    t = learn_pose_constraint(np.einsum("ij,njk->nik", task.T_world_ref[:3, :3], d.T_ref_obj[:, :3, :3]),
                              np.random.default_rng(0))
    # tilting the cup by 10 deg violates it; turning it about the learned frame's (near-vertical) z does not
    T0 = task.T_world_ref @ d.T_ref_obj[0]
    Rf = t.T0_w[:3, :3]
    assert Rf[2, 2] > np.cos(np.radians(10))  # the frame's z is within 10 deg of the world's vertical
    tilt = make_pose(Rotation.from_euler("x", np.radians(10)).as_matrix())
    turn = make_pose(Rf @ Rotation.from_euler("z", 1.2).as_matrix() @ Rf.T)
    assert t.contains(T0) and not t.contains(tilt @ T0) and t.contains(turn @ T0)


def test_exploration_can_reject_samples_the_pr2_cannot_hold():
    import pybullet as pb

    from mocap_io.transforms import translation
    from pipeline.learning.exploration import ExplorationConfig, explore
    from robots.robot import Robot
    from robots.robot_file import get_robot
    from robots.kinematics import IKConfig

    task = get_task("remove_nut")
    demo = load_demonstration(task, acfg=AlignConfig(n_poses=40))
    pose = learn_pose_constraint(np.einsum("ij,njk->nik", task.T_world_ref[:3, :3], demo.T_ref_obj[:, :3, :3]),
                                 np.random.default_rng(0), RVDConfig(max_failures=100))
    # the last demonstrated poses moved to the edge of the arm's reach (down and to the robot's right)
    edge = np.array([translation([0.26, -0.30, 0.0]) @ T for T in demo.T_ref_obj[-4:]])
    c = pb.connect(pb.DIRECT)
    try:
        robot = Robot.load(c, get_robot("pr2"), task.T_world_base, task.robot.joints)
        rng = np.random.default_rng(2)

        def reachable_fraction(ex):
            S = [S for pe in ex.poses for S in pe.samples]
            ok = [robot.ik(task.tool_pose_for_object(task.T_world_ref @ T), rng, cfg=IKConfig(max_restarts=8)).success
                  for T in S]
            return np.mean(ok), len(S)

        base = ExplorationConfig(n_total_max=8, n_feasible_max=8, n_workers=1)
        f_all, n_all = reachable_fraction(explore(task, edge, pose, 0.0009, base, seed=1))
        f_rej, n_rej = reachable_fraction(explore(task, edge, pose, 0.0009, replace(base, reject_unreachable=True), seed=1))
    finally:
        pb.disconnect(c)
    assert n_all > 0 and f_all < 0.9  # without the option, many samples are beyond the arm
    assert n_rej > 0 and f_rej == 1.0


def test_batched_rvd_volumes_equal_the_scalar_boxes():
    """RVD evaluates candidate frames in batches: the batched volumes equal the per-frame boxes (the
    shortest roll/yaw arcs and the pitch range) for the pose constraint and the guiding TSR's core."""
    from pipeline.learning.guiding import core_box_volumes, frame_coordinates
    from pipeline.learning.pose_constraint import angle_arc, euler_box, euler_box_volumes

    rng = np.random.default_rng(4)
    R = Rotation.random(random_state=1).as_matrix() @ Rotation.from_rotvec(rng.normal(0, 0.4, (60, 3))).as_matrix()
    R[:5] = R[:5] @ Rotation.from_euler("x", np.pi).as_matrix()  # roll across +-pi
    F = Rotation.random(12, random_state=2).as_matrix()
    scalar = [np.prod(np.maximum(np.subtract(*euler_box(np.einsum("ji,njk->nik", f, R))[::-1]), 1e-9)) for f in F]
    assert np.allclose(euler_box_volumes(F, R), scalar, rtol=1e-12)
    T = np.repeat(np.eye(4)[None], len(R), axis=0)
    T[:, :3, :3], T[:, :3, 3] = R, rng.normal(0, 0.1, (len(R), 3))
    origin = T[:, :3, 3].mean(axis=0)

    def core_volume(f):
        C = frame_coordinates(T, f, origin)
        ext = [np.ptp(C[:, k]) for k in range(3)] + [np.subtract(*angle_arc(C[:, 3])[::-1]), np.ptp(C[:, 4]),
                                                    np.subtract(*angle_arc(C[:, 5])[::-1])]
        return float(np.prod(np.maximum(ext, 1e-6)))

    assert np.allclose(core_box_volumes(F, T, origin), [core_volume(f) for f in F], rtol=1e-12)


def test_exploration_replay_logs_every_query():
    """The benchmark's raw baseline replays exactly the exploration's PyBullet queries: the logged run
    explores like explore() (same seeds, same queries)."""
    from pipeline.benchmarks.learning import explore_logged
    from pipeline.learning.exploration import ExplorationConfig, explore
    from pipeline.core.tsr import TSR

    task = get_task("remove_nut")
    poses = load_demonstration(task).T_ref_obj[[0, 100, 199]]
    free = TSR(np.eye(4), np.eye(4), np.array([[-np.inf, np.inf]] * 6))
    cfg = ExplorationConfig(n_total_max=30, n_feasible_max=15, n_workers=1)
    r = explore_logged(task, poses, range(3), free, 0.0009, cfg, seed=3)
    ex = explore(task, poses, free, 0.0009, cfg, seed=3)
    assert r["n_queries"] == ex.n_checks > 3 * 15
    assert r["replay_s"] > 0 and r["explore_s"] > 0


def test_adjacent_guiding_tsrs_share_their_hand_over_poses():
    """A nut spun fast at a segment boundary: the two TSRs fitted to their own segments' poses are apart in
    yaw; after learning's hand-over step both hold the hand-over pose (of the last pose of the one and the
    first of the other, the one nearer both)."""
    from mocap_io.transforms import make_pose, rpy_to_matrix
    from pipeline.learning.learn import _overlap_at_handovers
    from pipeline.core.tsr import TSR
    B = np.array([[-0.001, 0.001]] * 3 + [[-0.02, 0.02]] * 2 + [[-0.05, 0.05]])
    a = TSR(np.eye(4), np.eye(4), B)
    b = TSR(make_pose(rpy_to_matrix(np.array([0.0, 0.0, 0.25])), [0, 0, 0.01]), np.eye(4), B)
    last_a = make_pose(rpy_to_matrix(np.array([0.0, 0.0, 0.05])), [0, 0, 0.001])
    first_b = make_pose(rpy_to_matrix(np.array([0.0, 0.0, 0.2])), [0, 0, 0.009])
    assert not (a.contains(first_b) or b.contains(last_a))
    out = _overlap_at_handovers([((0, 10), a), ((10, 20), b), ((20, 30), None)], {9: last_a, 10: first_b})
    (_, a2), (_, b2), (_, free) = out
    H = first_b  # 0.15 rad beyond the first TSR; last_a is 0.2 rad beyond the second
    assert a2.contains(H) and b2.contains(H) and free is None
    assert np.isclose(a2.Bw[5, 1], 0.2 + 1e-3) and np.allclose(b2.Bw, b.Bw, atol=2e-4)  # b: a margin at most

