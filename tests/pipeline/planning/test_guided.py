"""The planner's logic on the tiny analytic arm of test_planning_foundations (no PyBullet): the TSR chain,
constrained shortcutting, the edge checker's motion bound, continuous joints, the plan() front door."""
from dataclasses import replace

import numpy as np
import pytest

from pipeline.planning import (CBiRRTConfig, EdgeChecker, PlanningProblem, chain_legs, guided_cbirrt, object_pose,
                               path_length, plan, project, shortcut, validate_path)
from pipeline.planning.problem import joint_delta, unwrap_path
from pipeline.core.tsr import TSR, TSRSet
from .test_foundations import PlanarArm, SlotWall, ik_to, problem

FREE_ROT = [[-np.inf, np.inf]] * 3


def box(x, y):
    return TSR(np.eye(4), np.eye(4), np.array([x, y, [-1, 1]] + FREE_ROT))


def test_chain_legs_follow_the_segments():
    pose = (box([-9, 9], [-9, 9]),)
    A, B, C = box([0, 1], [0, 1]), box([1, 2], [0, 1]), box([2, 3], [0, 1])
    # bounded -> bounded -> free: cross A into B under their union, leave B clear of the scene, then free space
    st = chain_legs([A, B, None], pose)
    assert [s.segment for s in st] == [0, 1, 2]
    assert isinstance(st[0].cons[-1], TSRSet) and st[0].target is B and st[0].prefer is A
    assert st[1].target is B and st[1].exit_clearance and st[1].cons == pose + (B,)
    assert st[2].target is None and st[2].cons == pose and st[2].region is None
    # free -> bounded -> bounded: enter A from free space clear of the scene, turned like the goal
    st = chain_legs([None, A, C], pose)
    assert st[0].cons == pose and st[0].target is A and st[0].exit_clearance and st[0].toward_goal
    assert st[-1].cons == pose + (C,) and st[-1].target is None
    # the hand-over to a free segment may leave the box by a margin (translation only)
    st = chain_legs([A, B, None], pose, exit_margin_m=0.006)
    Bx = st[1].target
    assert st[1].cons == pose + (Bx,) and st[1].region is Bx
    assert np.allclose(Bx.Bw[:3], B.Bw[:3] + [[-0.006, 0.006]]) and np.array_equal(Bx.Bw[3:], B.Bw[3:])
    assert st[0].target is B  # bounded -> bounded crossings are unchanged
    # consecutive free segments need one stage; no guiding at all is one free stage
    assert len(chain_legs([None, None], pose)) == 1
    assert chain_legs([], pose)[0].cons == pose


def test_under_the_passage_scope_only_the_guided_legs_keep_the_pose_constraint():
    """``outside`` replaces the pose constraint on the free legs; the leg into a passage ends on a pose that
    keeps it (``target_cons``), and the guided legs keep it as before."""
    pose, tilt = (box([-9, 9], [-9, 9]),), (box([-8, 8], [-8, 8]),)
    A, B = box([0, 1], [0, 1]), box([1, 2], [0, 1])
    st = chain_legs([None, A, B, None], pose, outside=tilt)
    assert [s.segment for s in st] == [0, 1, 2, 3]
    assert st[0].cons == tilt and st[0].pose == tilt and st[0].target is A and st[0].target_cons == pose
    assert st[1].cons[:1] == pose and st[1].pose == pose and isinstance(st[1].cons[-1], TSRSet)
    assert st[2].cons == pose + (st[2].target,) and st[2].pose == pose
    assert st[3].cons == tilt and st[3].pose == tilt and st[3].target is None
    # nothing kept outside: the free legs are unconstrained; a passage at the goal keeps the pose there
    st = chain_legs([None, A], pose, outside=())
    assert st[0].cons == () and st[0].target_cons == pose and st[1].cons == pose + (A,)
    # the task scope (no ``outside``): every leg keeps the pose constraint, and targets need nothing more
    assert all(s.pose == pose and s.target_cons == () for s in chain_legs([None, A, B, None], pose))


def test_shortcut_keeps_the_constraint_and_shortens():
    band = TSR(np.eye(4), np.eye(4), np.array([[0.5, 1.05], [-0.002, 0.002], [-1, 1]] + FREE_ROT))
    p0 = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(p0, (0.8, 0.0), np.array([0.3, -0.5, 0.2]))
    prob = problem(qa, qa, [band])  # (goal set below)
    # a zig-zag along the band: nodes on the line, visiting x = 0.8 -> 0.95 -> 0.85 -> 1.0
    qs = [qa]
    for x in (0.9, 0.95, 0.85, 0.9, 1.0):
        qs.append(ik_to(prob, (x, 0.0), qs[-1]))
    prob = problem(qa, qs[-1], [band])
    cfg = CBiRRTConfig(step_rad=0.03, shortcut_iters=60)
    edges = EdgeChecker(prob)
    short = shortcut(prob, edges, qs, (band,), cfg, np.random.default_rng(0), deadline=float("inf"))
    assert path_length(short) < path_length(qs) - 1e-3
    assert np.allclose(short[0], qs[0]) and np.allclose(short[-1], qs[-1])
    rep = validate_path(prob, np.array(short), constraints=(band,))
    assert rep.ok, rep.reason
    # a straight joint-space line between the ends would leave the band: shortcutting had to re-project
    mid = object_pose(prob, (qs[0] + qs[-1]) / 2)
    assert band.distance(mid) > 1e-3 and len(short) > 2



@pytest.mark.parametrize("task_space", [False, True])
def test_a_shortcut_checked_after_its_extension_is_the_one_checked_on_the_way(task_space):
    """Shortcut detours are extended with every edge taken as free and checked afterwards: across the slot
    wall and beside it, in joint and task space, the same detour (or none) as the extension that checks
    each edge as it goes."""
    from mocap_io.transforms import make_pose
    from pipeline.planning.shortcut import _extend_to, _shortcut_detour
    from pipeline.planning.projection import project

    prob = problem(np.zeros(3), np.zeros(3))
    edges = EdgeChecker(prob)
    cfg = CBiRRTConfig(step_rad=0.05)
    rng = np.random.default_rng(3)
    outcomes = set()
    def reach(xy, q_seed):
        t = TSR(make_pose(None, [xy[0], xy[1], 0.0]), np.eye(4), np.array([[0, 0]] * 3 + [[-np.inf, np.inf]] * 3))
        return project(prob, q_seed, [t])

    for _ in range(60):
        qa = reach((rng.uniform(0.8, 1.15), rng.uniform(-0.2, 0.2)), rng.uniform(-0.5, 0.5, 3))
        qb = None if qa is None else reach((rng.uniform(0.8, 1.15), rng.uniform(-0.2, 0.2)), qa)
        if qb is None or prob.checker.in_collision(qa) or prob.checker.in_collision(qb):
            continue
        eager = _extend_to(prob, edges, qa, qb, (), cfg, task_space)
        lazy = _shortcut_detour(prob, edges, qa, qb, float("inf"), (), cfg, task_space)
        assert (eager is None) == (lazy is None)
        if eager is not None:
            assert len(eager) == len(lazy) and all(np.array_equal(a, b) for a, b in zip(eager, lazy))
        outcomes.add(eager is None)
    assert outcomes == {True, False}  # some detours are blocked by the wall, some are not

def test_edge_checker_bounds_the_speed_of_every_point():
    prob = problem(np.zeros(3), np.zeros(3))
    ec = EdgeChecker(prob)
    rng = np.random.default_rng(2)
    for _ in range(40):
        q0 = rng.uniform(-1.5, 1.5, 3)
        q1 = q0 + rng.uniform(-0.3, 0.3, 3)
        M = ec.motion_rates(q0, q1)[1]
        s = np.linspace(0, 1, 401)
        # the tool and a point 0.1 m beyond it on the last link (the gripper's reach in LINK_REACH_M)
        P = []
        for si in s:
            T = prob.robot.fk(q0 + (q1 - q0) * si)
            P.append([T[:3, 3], T[:3, 3] + T[:3, 0] * 0.1])
        P = np.array(P)
        speed = np.linalg.norm(np.diff(P, axis=0), axis=2).max() * (len(s) - 1)
        assert speed <= M * 1.001
        # the held object's own bound: its points lie within object_radius_m of the tool (a 2 mm ball)
        M_obj, M_all = ec.motion_rates(q0, q1)
        assert M_all == M and M_obj <= M
        ball = []
        for si in s:
            T = prob.robot.fk(q0 + (q1 - q0) * si)
            ball.append([T[:3, 3] + T[:3, :3] @ np.array([np.cos(a), np.sin(a), 0.0]) * prob.object_radius_m
                         for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)])
        ball = np.array(ball)
        assert np.linalg.norm(np.diff(ball, axis=0), axis=2).max() * (len(s) - 1) <= M_obj * 1.001



def test_edge_ends_kept_between_edges_give_the_bounds_computed_afresh():
    """The edge checker keeps the last edge ends' lever arms and Jacobians: consecutive edges of an extension
    share an end. The bounds are those computed from scratch, also when ends come back after eviction."""
    from pipeline.planning.validation import motion_bounds

    prob = problem(np.zeros(3), np.zeros(3))
    ec = EdgeChecker(prob)
    rng = np.random.default_rng(4)
    Q = [rng.uniform(-1.5, 1.5, 3)]
    for _ in range(30):
        Q.append(Q[-1] + rng.uniform(-0.3, 0.3, 3) * rng.choice([1e-3, 1.0]))  # short and long edges
    for k in list(range(len(Q) - 1)) + [3, 0, 7]:
        assert ec.motion_rates(Q[k], Q[k + 1]) == motion_bounds(prob, Q[k], Q[k + 1])

def test_continuous_joints_are_compared_the_short_way():
    arm = PlanarArm()
    arm.continuous = np.array([False, False, True])
    d = joint_delta(arm, np.array([0, 0, 3.0]), np.array([0, 0, -3.0]))
    assert np.isclose(d[2], 2 * np.pi - 6.0)
    P = unwrap_path(arm, [[0, 0, 3.0], [0, 0, -3.0], [0.1, 0, -2.9]])
    assert np.allclose(np.diff(P[:, 2]), [2 * np.pi - 6.0, 0.1])


def planar_box(x, y):
    """A box the planar arm can move in: z = 0, only yaw free."""
    return TSR(np.eye(4), np.eye(4), np.array([x, y, [0, 0], [0, 0], [0, 0], [-np.inf, np.inf]]))


def _slot_problem_with_chain():
    """Start in front of the wall beside the slot, goal behind it; the guiding chain: a box in front of the
    slot, then the slot itself (a 4 mm wide corridor through the 2 cm wall)."""
    base = problem(np.zeros(3), np.zeros(3))
    qa = ik_to(base, (0.9, 0.05), np.array([0.3, -0.5, 0.2]))
    qb = ik_to(base, (1.06, 0.0), qa)
    approach = planar_box([0.94, 0.99], [-0.002, 0.002])
    slot = planar_box([0.975, 1.07], [-0.002, 0.002])
    arm = base.robot
    cfg_ik = {}

    def ik(T_tool, rng, seed=None):
        q = project(base, seed if seed is not None else qa, [TSR(T_tool, np.eye(4), np.array([[0, 0]] * 3 + FREE_ROT))])
        cfg_ik["n"] = cfg_ik.get("n", 0) + 1
        return q

    return PlanningProblem(robot=arm, checker=SlotWall(arm), q_start=qa, q_goals=[qb], T_tool_object=np.eye(4),
                           object_radius_m=0.002, clearance_m=0.003, guiding=(None, approach, slot), ik=ik), cfg_ik


def test_guided_planner_threads_the_chain_and_validates():
    prob, calls = _slot_problem_with_chain()
    exact = CBiRRTConfig(step_rad=0.05, timeout_s=60, exit_clearance_m=0.0, guiding_margin_m=0.0)
    res = guided_cbirrt(prob, np.random.default_rng(0), exact, use_pose=False, use_guiding=True)
    assert res.status == "success", res.reason
    assert calls["n"] > 0  # the chain sampled configurations in the next TSR by IK
    assert len(res.edge_constraints) == len(res.path) - 1
    rep = validate_path(prob, res.path, edge_constraints=res.edge_constraints)
    assert rep.ok, rep.reason
    # every edge of the last stage stays in the slot's TSR
    slot = prob.guiding[-1]
    last = [i for i, c in enumerate(res.edge_constraints) if any(x is slot for x in c)]
    assert last and all(slot.distance(object_pose(prob, res.path[i + 1])) <= 1e-3 for i in last)
    again = guided_cbirrt(prob, np.random.default_rng(0), exact, use_pose=False, use_guiding=True)
    assert np.array_equal(res.path, again.path)
    # with a guiding margin the stages plan in the TSRs widened by it (translation only), and validate so
    wide = guided_cbirrt(prob, np.random.default_rng(0), replace(exact, guiding_margin_m=0.002), use_pose=False,
                         use_guiding=True)
    assert wide.status == "success" and validate_path(prob, wide.path, edge_constraints=wide.edge_constraints).ok
    used = {id(x): x for c in wide.edge_constraints for x in c}.values()
    assert not any(x is slot for x in used)
    assert any(np.allclose(x.Bw[:3], slot.Bw[:3] + [[-0.002, 0.002]]) and np.array_equal(x.Bw[3:], slot.Bw[3:])
               and np.array_equal(x.T0_w, slot.T0_w) for x in used if isinstance(x, TSR))


def test_plan_front_door():
    prob, _ = _slot_problem_with_chain()
    with pytest.raises(ValueError, match="unknown planning method"):
        plan(prob, "teleport", rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="Generator"):
        plan(prob, "cbirrt")
    cup_like = replace(prob, requirement=lambda T: True)
    r = plan(cup_like, "cbirrt", rng=np.random.default_rng(0))
    assert r.status == "not_applicable" and "pose constraint" in r.reason
    r = plan(prob, "cbirrt-guiding", CBiRRTConfig(step_rad=0.05, timeout_s=60, exit_clearance_m=0.0),
             rng=np.random.default_rng(1))
    assert r.status == "success" and r.stats["validation"]["ok"]
    # a failure names where the search stalled: an unguided plan has no segments to name
    no_time = CBiRRTConfig(step_rad=0.05, timeout_s=1e-6, exit_clearance_m=0.0)
    r = plan(prob, "cbirrt", no_time, rng=np.random.default_rng(0))
    assert r.status == "failure" and r.reason.startswith("no path from the start into the goal")
    r = plan(prob, "cbirrt-guiding", no_time, rng=np.random.default_rng(0))
    assert r.status == "failure" and r.reason.startswith("no path from segment 0 -> 1 into segment 1's guiding TSR")


class SlotWallWithDistance(SlotWall):
    """A thin slot wall (4 mm at x = 0.7, slot |y| < 5 mm) with exact distances of the 2 mm ball at the tool
    to its two solid blocks (for the edge checker's conservative advancement); the arm's links are not
    modelled (their distance is the cap)."""

    half, x = 0.002, 0.7

    def _dist(self, q):
        p = self.robot.fk(q)[:3, 3]
        dx = max(abs(p[0] - self.x) - self.half, 0.0)
        dy = max(self.gap - abs(p[1]), 0.0)  # distance to the nearer solid block in y (0 beside the slot)
        return float(np.hypot(dx, dy)) - self.r

    def in_collision(self, q, tol_m=None):
        self.n += 1
        return self._dist(q) < 0

    def clearance(self, q, max_m):
        return min(self._dist(q), max_m)

    def clearances(self, q, object_max_m, arm_max_m, set_q=True):
        d = np.inf if object_max_m is None else min(self._dist(q), object_max_m)
        return d, (np.inf if arm_max_m is None else arm_max_m)


def test_conservative_advancement_does_not_tunnel_through_a_wall():
    arm = PlanarArm()
    prob = PlanningProblem(robot=arm, checker=SlotWallWithDistance(arm), q_start=np.zeros(3), q_goals=[np.zeros(3)],
                           T_tool_object=np.eye(4), object_radius_m=0.002, clearance_m=0.003)
    ec = EdgeChecker(prob, coarse_m=0.1)  # a loose cap: the clearances alone must stop the tunnelling
    qa = ik_to(prob, (0.65, 0.02), np.array([0.3, -0.5, 0.2]))
    for y in np.linspace(0.02, 0.2, 10):
        # across the 4 mm wall beside the slot: both ends free, the middle inside the wall
        qa = ik_to(prob, (0.65, y), qa)
        J, _ = arm.jacobian(qa)
        qb = qa + np.linalg.pinv(J[:2]) @ np.array([0.1, 0.0])  # about 10 cm along x, joint-space straight
        assert not prob.checker.in_collision(qa) and not prob.checker.in_collision(qb)
        assert not ec.free(qa, qb), f"tunnelled through the wall at y = {y:.2f}"
    # through the slot itself: free (the steps near its walls are floored, so the edge ends)
    qc = ik_to(prob, (0.69, 0.0), qa)
    qd = ik_to(prob, (0.71, 0.0), qc)
    assert ec.free(qc, qd)


def test_a_stuck_chain_starts_over_with_twice_the_budget(monkeypatch):
    """The restart logic of guided_cbirrt: an attempt that runs out of its budget is started over (budget
    doubling), a structural failure is not, and a plain single-stage search is never restarted."""
    import pipeline.planning.guided as G
    from pipeline.planning.cbirrt import PlanResult

    import types

    calls = []
    clock = types.SimpleNamespace(perf_counter=lambda: 1000.0)  # a clock that stands still: exact budgets
    monkeypatch.setattr(G, "time", clock)

    def fake_attempt(problem, rng, cfg, stages, edges, base, stats, t0, deadline):
        calls.append(deadline - clock.perf_counter())
        if len(calls) < 3:
            return PlanResult("failure", None, 0.0, {}, "no path from segment 1 into the goal"), True
        return PlanResult("success", np.zeros((2, 3)), 0.0, {}), False

    monkeypatch.setattr(G, "_chain_attempt", fake_attempt)
    band = box([0.5, 1.05], [-0.01, 0.01])
    prob = problem(np.zeros(3), np.zeros(3))
    prob = PlanningProblem(**{**prob.__dict__, "guiding": (band, band)})
    res = G.guided_cbirrt(prob, np.random.default_rng(0), CBiRRTConfig(timeout_s=100.0, restart_after_s=2.0))
    assert res.status == "success" and res.stats["attempts"] == 3
    assert calls == [2.0, 4.0, 8.0]
    # a failure that a new attempt cannot mend is returned at once
    calls.clear()
    monkeypatch.setattr(G, "_chain_attempt", lambda *a: (fake_attempt(*a)[0], False))
    res = G.guided_cbirrt(prob, np.random.default_rng(0), CBiRRTConfig(timeout_s=100.0, restart_after_s=2.0))
    assert res.status == "failure" and res.stats["attempts"] == 1
    # one stage (no guiding): no restarts, the whole time limit
    calls.clear()
    monkeypatch.setattr(G, "_chain_attempt", fake_attempt)
    G.guided_cbirrt(prob, np.random.default_rng(0), CBiRRTConfig(timeout_s=100.0, restart_after_s=2.0), use_guiding=False)
    assert calls == [100.0]
