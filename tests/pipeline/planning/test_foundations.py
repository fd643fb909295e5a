"""Projection, edge resolution and path validation on a tiny analytic robot (no PyBullet)."""
import numpy as np

from mocap_io.transforms import make_pose
from pipeline.planning import CBiRRTConfig, PlanningProblem, edge_steps, object_pose, project, validate_path
from pipeline.core.tsr import TSR


class PlanarArm:
    """Three revolute joints about z in the xy plane; the tool frame at the tip, x along the last link."""

    def __init__(self, lengths=(0.5, 0.4, 0.2)):
        self.L = np.array(lengths)
        self.lower = np.full(3, -np.pi)
        self.upper = np.full(3, np.pi)
        self.continuous = np.zeros(3, dtype=bool)

    def _frames(self, q):
        a = np.cumsum(q)
        pts = [np.zeros(3)]
        for k in range(3):
            pts.append(pts[-1] + self.L[k] * np.array([np.cos(a[k]), np.sin(a[k]), 0.0]))
        return a, np.array(pts)

    def fk(self, q):
        a, pts = self._frames(q)
        c, s = np.cos(a[-1]), np.sin(a[-1])
        return make_pose(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), pts[-1])

    def joint_origins(self, q):
        return self._frames(q)[1][:3]

    def jacobian(self, q, point_tool=None):
        T = self.fk(q)
        p = T[:3, 3] if point_tool is None else T[:3, :3] @ point_tool + T[:3, 3]
        J = np.zeros((6, 3))
        for k, o in enumerate(self.joint_origins(q)):
            J[:3, k] = np.cross([0, 0, 1.0], p - o)
            J[5, k] = 1.0
        return J, T


class SlotWall:
    """A wall 2 cm thick at x = 1.0 with a slot |y| < 5 mm; the held object is a 2 mm ball at the tool."""

    def __init__(self, robot, r_obj=0.002, gap=0.005):
        self.robot, self.r, self.gap = robot, r_obj, gap
        self.n = 0

    def in_collision(self, q):
        self.n += 1
        p = self.robot.fk(q)[:3, 3]
        return abs(p[0] - 1.0) < 0.01 + self.r and abs(p[1]) > self.gap - self.r


def problem(q0, q1, constraints=()):
    arm = PlanarArm()
    return PlanningProblem(robot=arm, checker=SlotWall(arm), q_start=np.asarray(q0), q_goals=[np.asarray(q1)],
                           T_tool_object=np.eye(4), object_radius_m=0.002, clearance_m=0.003,
                           constraints=tuple(constraints))


def ik_to(prob, xy, q_seed):
    """Configurations by projection onto a point TSR (tests the projection as it goes)."""
    t = TSR(make_pose(None, [xy[0], xy[1], 0.0]), np.eye(4), np.array([[0, 0]] * 3 + [[-np.inf, np.inf]] * 3))
    q = project(prob, q_seed, [t])
    assert q is not None
    return q


def test_projection_lands_on_the_constraint_within_tolerance():
    prob = problem(np.zeros(3), np.zeros(3))
    line = TSR(np.eye(4), np.eye(4), np.array([[0.8, 1.05], [0, 0], [-1, 1]] + [[-np.inf, np.inf]] * 3))
    rng = np.random.default_rng(0)
    for _ in range(20):
        q0 = rng.uniform(-1, 1, 3) * [0.4, 0.6, 0.6]
        q = project(prob, q0, [line])
        assert q is not None
        assert line.distance(object_pose(prob, q)) <= 1e-3
        assert np.all(q >= prob.robot.lower) and np.all(q <= prob.robot.upper)


def test_edge_steps_bound_the_object_motion():
    prob = problem(np.zeros(3), np.zeros(3))
    rng = np.random.default_rng(1)
    res = 0.0015
    for _ in range(30):
        q0 = rng.uniform(-1, 1, 3)
        q1 = q0 + rng.uniform(-0.08, 0.08, 3)  # a planner's edge
        n = edge_steps(prob, q0, q1, res)
        f = 20
        s = np.linspace(0, 1, f * n + 1)
        P = np.array([object_pose(prob, q0 + (q1 - q0) * si)[:3, 3] for si in s])
        # the largest motion of the object from a check until the next one (f fine samples per step)
        fine_max = max(np.max(np.linalg.norm(P[k * f:(k + 1) * f + 1] - P[k * f], axis=1)) for k in range(n))
        assert fine_max <= res
        assert n > 1


def test_validate_path_catches_a_tunnelling_path_and_accepts_the_slot():
    arm_prob = problem(np.zeros(3), np.zeros(3))
    seed = np.array([0.3, -0.5, 0.2])
    qa = ik_to(arm_prob, (0.97, 0.02), seed)   # in front of the wall, beside the slot
    qb = ik_to(arm_prob, (1.03, 0.02), qa)     # behind it
    prob = problem(qa, qb)
    assert not prob.checker.in_collision(qa) and not prob.checker.in_collision(qb)
    rep = validate_path(prob, np.array([qa, qb]))  # both ends free; the straight line passes through the wall
    assert not rep.ok and "collision" in rep.reason
    # the same ends joined through the slot are valid
    qs = [qa, ik_to(prob, (0.97, 0.0), qa), ik_to(prob, (1.0, 0.0), qa), ik_to(prob, (1.03, 0.0), qa), qb]
    rep = validate_path(prob, np.array(qs))
    assert rep.ok, rep.reason
    assert rep.n_checks > 20  # dense: half a 3 mm clearance between checks


def test_validate_path_checks_constraints_limits_and_ends():
    prob0 = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(prob0, (0.9, 0.0), np.array([0.3, -0.5, 0.2]))
    qb = ik_to(prob0, (0.95, 0.0), qa)
    band = TSR(np.eye(4), np.eye(4), np.array([[-np.inf, np.inf], [-0.001, 0.001], [-1, 1]] + [[-np.inf, np.inf]] * 3))
    prob = problem(qa, qb, [band])
    assert validate_path(prob, np.array([qa, qb])).ok
    detour = ik_to(prob, (0.92, 0.03), qa)
    r = validate_path(prob, np.array([qa, detour, qb]))
    assert not r.ok and "constraint" in r.reason
    r = validate_path(prob, np.array([qa, qa]))
    assert not r.ok and "goal" in r.reason
    far = qb.copy()
    far[0] = 4.0
    assert "joint limits" in validate_path(prob, np.array([qa, far])).reason


def test_problem_for_a_real_task(client):
    """The PR2 problem: start configuration at the task's start pose, goals, constraints in the world."""
    from pipeline.learning.demonstration import AlignConfig, load_demonstration
    from pipeline.learning.learn import LearnConfig, learn
    from pipeline.plan_stage import problem_for_task
    from pipeline.learning.pose_constraint import RVDConfig
    from dataclasses import replace
    from tasks import build_scene, get_task

    task = get_task("remove_nut")
    demo = load_demonstration(task, acfg=AlignConfig(n_poses=40))
    cfg = LearnConfig(exploration=replace(LearnConfig().exploration, n_total_max=20, n_feasible_max=10, n_workers=1),
                      rvd=RVDConfig(max_failures=80))
    L = learn(task, demo, cfg, np.random.default_rng(0))
    scene = build_scene(task, client, with_robot=True)
    prob = problem_for_task(task, scene, L, np.random.default_rng(1))
    T = object_pose(prob, prob.q_start)
    assert np.linalg.norm(T[:3, 3] - task.T_world_start[:3, 3]) < 1e-3
    assert len(prob.q_goals) >= 1 and len(prob.constraints) == 1 and len(prob.guiding) == len(L.segments)
    (s, e), local = next((g for g in L.guiding_ref if g[1] is not None))
    world = prob.guiding[[g[1] for g in L.guiding_ref].index(local)]
    for T_ref in L.T_ref_obj[s:e]:  # the same region, seen from the world
        assert np.isclose(world.distance(task.T_world_ref @ T_ref), local.distance(T_ref), atol=1e-9)


def test_cbirrt_threads_the_slot_and_its_path_validates():
    from pipeline.planning import CBiRRTConfig, cbirrt

    arm_prob = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(arm_prob, (0.95, 0.03), np.array([0.3, -0.5, 0.2]))
    qb = ik_to(arm_prob, (1.05, -0.03), qa)
    prob = problem(qa, qb)
    res = cbirrt(prob, np.random.default_rng(0), CBiRRTConfig(step_rad=0.05, timeout_s=60))
    assert res.status == "success", res.reason
    rep = validate_path(prob, res.path)
    assert rep.ok, rep.reason
    # deterministic for a seed
    again = cbirrt(prob, np.random.default_rng(0), CBiRRTConfig(step_rad=0.05, timeout_s=60))
    assert np.array_equal(res.path, again.path)


def test_cbirrt_keeps_a_constraint_on_every_node():
    from pipeline.planning import CBiRRTConfig, cbirrt

    band = TSR(np.eye(4), np.eye(4), np.array([[0.5, 1.05], [-0.002, 0.002], [-1, 1]] + [[-np.inf, np.inf]] * 3))
    p0 = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(p0, (0.8, 0.0), np.array([0.3, -0.5, 0.2]))
    qb = ik_to(p0, (1.04, 0.0), qa)
    prob = problem(qa, qb, [band])
    res = cbirrt(prob, np.random.default_rng(3), CBiRRTConfig(step_rad=0.05, timeout_s=60))
    assert res.status == "success", res.reason
    assert res.stats["counts"]["projection"] > 0
    assert all(band.distance(object_pose(prob, q)) <= 1e-3 for q in res.path)


def test_nearest_in_bounds_is_inside_and_no_farther_than_needed():
    from pipeline.planning import nearest_in_bounds
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(4)
    T0 = make_pose(Rotation.from_euler("xyz", [0.2, -0.3, 0.9]).as_matrix(), [0.1, 0.2, 0.3])
    t = TSR(T0, np.eye(4), np.array([[-0.01, 0.01], [-0.02, 0.0], [0, 0.05], [3.0, 3.3], [-0.1, 0.1], [-0.2, 0.2]]))
    for _ in range(100):
        T = T0 @ make_pose(Rotation.from_rotvec(rng.normal(0, 0.8, 3)).as_matrix(), rng.normal(0, 0.05, 3))
        N = nearest_in_bounds(t, T)
        assert t.distance(N) < 1e-9
        if t.distance(T) < 1e-12:
            assert np.allclose(N, T)


def _elbow_configs(arm, x, y, phi):
    """Both 3R solutions (elbow up, elbow down) for the tool at (x, y) pointing along phi."""
    wx, wy = x - arm.L[2] * np.cos(phi), y - arm.L[2] * np.sin(phi)
    l1, l2 = arm.L[0], arm.L[1]
    c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    out = []
    for s in (1.0, -1.0):
        q2 = s * np.arccos(c2)
        q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        out.append(np.array([q1, q2, phi - q1 - q2]))
    return out


def test_task_space_join_prefers_a_node_in_the_same_arm_posture():
    """Two nodes hold the object at almost the same pose with the elbow up and down: by pose alone the
    nearest is the elbow-down one; with the joint-space term, the one in the posture of the joining
    configuration (the trees can then join without swinging the arm inside a passage)."""
    from pipeline.planning.task_space import PoseTree

    prob = problem(np.zeros(3), np.zeros(3))
    arm = prob.robot
    up, _ = _elbow_configs(arm, 0.8, 0.1, 0.3)
    _, down = _elbow_configs(arm, 0.8005, 0.1, 0.3)
    assert np.allclose(arm.fk(up)[:2, 3], [0.8, 0.1]) and np.allclose(arm.fk(down)[:2, 3], [0.8005, 0.1])
    assert np.linalg.norm(up - down) > 1.0
    tree = PoseTree(prob, [up, down])
    T = arm.fk(_elbow_configs(arm, 0.801, 0.1, 0.3)[0])
    q_join = _elbow_configs(arm, 0.801, 0.1, 0.3)[0]  # elbow up
    assert tree.nearest_pose(T, 0.02) == 1
    assert tree.nearest_pose(T, 0.02, q_join, 0.02) == 0
    assert tree.nearest_pose(T, 0.02, _elbow_configs(arm, 0.801, 0.1, 0.3)[1], 0.02) == 1


def test_ompl_rrtconnect_plans_on_the_analytic_arm():
    """OMPL's RRTConnect behind the same problem: the same checker and edge checking, start and goal kept,
    and the path validates independently."""
    from pipeline.planning import plan
    from pipeline.planning.ompl_backend import ompl_available

    if not ompl_available():
        import pytest

        pytest.skip("the ompl package is not installed")
    p0 = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(p0, (0.6, 0.2), np.array([0.3, 0.4, 0.2]))
    qb = ik_to(p0, (0.5, -0.3), np.array([-0.4, -0.3, 0.1]))
    prob = problem(qa, qb)
    res = plan(prob, "ompl-rrtconnect", CBiRRTConfig(step_rad=0.05, timeout_s=20), rng=np.random.default_rng(0))
    assert res.status == "success", res.reason
    assert res.method == "ompl-rrtconnect" and res.stats["validation"]["ok"]
    assert np.allclose(res.path[0], qa) and np.allclose(res.path[-1], qb)
    assert len(res.edge_constraints) == len(res.path) - 1 and all(c == () for c in res.edge_constraints)
    assert validate_path(prob, res.path).ok
