import numpy as np
import pybullet as pb
import pytest

from mocap_io.transforms import axis_angle_matrix, make_pose, pose_from_pq
from robots.collision import PyBulletArmChecker
from robots.self_collision import self_collision_pairs
from robots.kinematics import IKConfig
from robots.robot import Robot
from robots.robot_file import ROBOT_NAMES, get_robot
from tasks.geometry import Body, box, create_body

T_BASE = make_pose(axis_angle_matrix([0, 0, 1], 0.4), [0.3, -0.2, 0.0])


@pytest.fixture
def pr2(client):
    return Robot.load(client, get_robot("pr2"), T_BASE, {"torso_lift_joint": 0.15})


@pytest.fixture(params=ROBOT_NAMES)
def robot(client, request):
    """Each built-in robot, at a turned and shifted base."""
    return Robot.load(client, get_robot(request.param), T_BASE)


def test_urdf_comes_from_the_installed_package():
    for name in ROBOT_NAMES:
        spec = get_robot(name)
        assert spec.source.is_file() and "example-robot-data" in str(spec.source)
        assert spec.urdf.is_file() and "package://" not in spec.urdf.read_text()


def test_arm_group_limits_from_urdf(pr2):
    L = pr2.limits
    assert L.lower.shape == (7,)
    # r_forearm_roll_joint and r_wrist_roll_joint are continuous
    assert list(L.continuous) == [False, False, False, False, True, False, True]
    assert np.isclose(L.lower[3], -2.3213) and np.isclose(L.upper[3], 0.0)  # elbow flex
    assert np.all(L.velocity > 0) and np.all(np.isfinite(L.velocity))


def test_torso_and_base_pose(pr2):
    s = pb.getJointState(pr2.body, pr2.joint_index["torso_lift_joint"], physicsClientId=pr2.client)
    assert np.isclose(s[0], 0.15)
    p, _ = pb.getBasePositionAndOrientation(pr2.body, physicsClientId=pr2.client)
    assert np.allclose(p, [0.3, -0.2, 0.0], atol=1e-9)


def test_pinocchio_fk_matches_pybullet(robot, rng):
    """Pinocchio's FK (held joints folded in, tool offset applied) is PyBullet's tool pose, base moved."""
    for _ in range(30):
        q = robot.kin.random_q(rng)
        robot.set_arm(q)
        assert np.allclose(robot.fk(q), robot.pybullet_tool_pose(), atol=1e-6)


def test_jacobian_matches_finite_differences(robot, rng):
    kin = robot.kin
    for _ in range(5):
        q = kin.random_q(rng)
        J, T = kin.jacobian(q)
        eps = 1e-6
        for k in range(kin.dof):
            dq = np.zeros(kin.dof)
            dq[k] = eps
            e = kin.pose_error(kin.fk(q + dq), T) / eps
            assert np.allclose(J[:, k], e, atol=1e-4)


def test_ik_reaches_random_reachable_targets_within_tolerance_and_limits(robot, rng):
    cfg = IKConfig()
    for _ in range(25):
        T = robot.fk(robot.kin.random_q(rng))
        r = robot.ik(T, rng)
        assert r.success, r.reason
        assert robot.kin.within_limits(r.q)
        e = robot.kin.pose_error(T, robot.fk(r.q))
        assert np.linalg.norm(e[:3]) <= cfg.pos_tol_m and np.linalg.norm(e[3:]) <= cfg.rot_tol_rad


def test_ik_failure_says_how_far(robot, rng):
    T = make_pose(np.eye(3), [3.0, 0.0, 1.0])  # far outside the reach
    r = robot.ik(T, rng, cfg=IKConfig(max_restarts=2))
    assert not r.success and r.q is None
    assert r.pos_err_m > 1.0 and "cm" in r.reason


def test_ik_is_deterministic_for_a_seed(robot):
    T = robot.fk(robot.spec.rest + 0.2)
    a = robot.ik(T, np.random.default_rng(7))
    b = robot.ik(T, np.random.default_rng(7))
    assert a.success and np.array_equal(a.q, b.q)


def test_pr2_gripper_opening_is_measured_between_the_fingertips(pr2):
    pr2.set_gripper(0.03)
    l, r = pr2.link_index["r_gripper_l_finger_tip_link"], pr2.link_index["r_gripper_r_finger_tip_link"]
    d = min(c[8] for c in pb.getClosestPoints(pr2.body, pr2.body, 1.0, l, r, physicsClientId=pr2.client))
    assert abs(d - 0.03) < 0.002


def test_panda_gripper_opening_is_linear_in_its_fingers(client):
    panda = Robot.load(client, get_robot("panda"))
    panda.set_gripper(0.05)
    f1, f2 = (pb.getJointState(panda.body, panda.joint_index[n], physicsClientId=client)[0]
              for n in ("panda_finger_joint1", "panda_finger_joint2"))
    assert np.isclose(f1, 0.025) and np.isclose(f2, 0.025)
    panda.set_gripper(0.5)  # wider than the hand opens: at its limit
    assert np.isclose(pb.getJointState(panda.body, panda.joint_index["panda_finger_joint1"], physicsClientId=client)[0], 0.04)


def test_tool_frame_is_the_projects_convention(robot):
    """x approaches, the fingers close along y: the two fingertip-side links sit on either side of the tool
    origin along the tool's y axis."""
    robot.set_gripper(0.04)
    g = robot.spec.gripper
    T = robot.pybullet_tool_pose()
    tips = (g.fingertips or [n for n in g.links if "tip" in n] or [n for n in g.links if "finger" in n])[:2]
    ys = []
    for n in tips:
        s = pb.getLinkState(robot.body, robot.link_index[n], computeForwardKinematics=True, physicsClientId=robot.client)
        ys.append((np.linalg.inv(T) @ np.r_[s[4], 1.0])[1])
    assert ys[0] * ys[1] < 0 and min(abs(y) for y in ys) > 0.005
    assert abs(ys[0] + ys[1]) < 0.01  # the origin is between them


def test_self_collision_pairs_cached_and_on_the_arm(robot):
    d = self_collision_pairs(robot.spec)
    check = {tuple(p) for p in d["check"]}
    assert len(check) > 3
    arm = {robot.link_name[j] for j in PyBulletArmChecker(robot, []).arm_links}
    assert all(a in arm or b in arm for a, b in check)  # every checked pair involves a link the arm moves


def _checker_with_box(pr2, center, half, attached=None, T_tool_object=None):
    b = create_body(pr2.client, Body("box", (box(center, half),)), np.eye(4))
    return b, PyBulletArmChecker(pr2, [b], attached, T_tool_object, names={b: "box"})


def test_arm_vs_environment(pr2, rng):
    q = np.array([-0.4, 0.2, -1.4, -1.2, 0.0, -0.6, 0.0])
    T = pr2.fk(q)
    pr2.set_gripper(0.03)
    _, chk = _checker_with_box(pr2, T[:3, 3], [0.02, 0.02, 0.02])  # a box between the fingers
    assert chk.in_collision(q)
    assert {c.b for c in chk.contacts(q)} == {"box"}
    assert all("r_gripper" in c.a for c in chk.contacts(q))
    q2 = q.copy()
    q2[0] -= 1.0  # swing away from the box
    assert not any("box" in (c.a, c.b) for c in chk.contacts(q2))


def test_attached_object_vs_environment_but_not_vs_its_gripper(pr2):
    q = np.array([-0.4, 0.2, -1.4, -1.2, 0.0, -0.6, 0.0])
    T_tool = pr2.fk(q)
    obj = create_body(pr2.client, Body("obj", (box([0, 0, 0], [0.01, 0.015, 0.01]),), mass_kg=0.1), T_tool)
    T_tool_obj = make_pose(np.eye(3), [0.0, 0.0, 0.0])  # held between the fingertips
    wall_c = (T_tool @ make_pose(np.eye(3), [0.0, 0.0, -0.03]))[:3, 3]  # just below the object
    wall, chk = _checker_with_box(pr2, wall_c, [0.05, 0.05, 0.005], obj, T_tool_obj)
    pr2.set_gripper(0.02)
    # the object overlaps the fingers (its gripper): not a collision
    assert not any(c.a == "attached" and "gripper" in c.b or c.b == "attached" and "gripper" in c.a
                   for c in chk.contacts(q))
    # move the object down into the wall: collision of the attached object only
    chk.T_tool_object = make_pose(np.eye(3), [0.0, 0.0, -0.022])
    cs = chk.contacts(q)
    assert any("attached" in (c.a, c.b) for c in cs)


def test_self_collision_is_detected_and_real(pr2, rng):
    """Find a configuration the checker calls self-colliding; getClosestPoints (which ignores collision
    filters) must confirm a penetration between the reported links."""
    chk = PyBulletArmChecker(pr2, [])
    for _ in range(3000):
        q = pr2.kin.random_q(rng)
        cs = chk.contacts(q)
        if cs:
            break
    else:
        pytest.fail("no self-collision found in 3000 random configurations")
    c = cs[0]
    la, lb = (pr2.link_index[n.split("/", 1)[1]] for n in (c.a, c.b))
    d = min(p[8] for p in pb.getClosestPoints(pr2.body, pr2.body, 0.0, la, lb, physicsClientId=pr2.client))
    assert d < 0
    assert chk.in_collision(q)


def test_world_frame_arm_model_for_planners(pr2, rng):
    from pipeline.planning import RobotModel

    m = pr2.model()
    assert isinstance(m, RobotModel)
    q = pr2.kin.random_q(rng)
    pr2.set_arm(q)
    assert np.allclose(m.fk(q), pr2.pybullet_tool_pose(), atol=1e-6)
    # joint origins: the shoulder pan joint's origin agrees with PyBullet's link frame
    o = m.joint_origins(q)
    s = pb.getLinkState(pr2.body, pr2.joint_index["r_shoulder_pan_joint"], computeForwardKinematics=True,
                        physicsClientId=pr2.client)
    assert np.allclose(o[0], s[4], atol=1e-6)
    # Jacobian of a point on the held object, in the world, against finite differences
    pt = np.array([0.05, 0.02, -0.03])
    J, T = m.jacobian(q, pt)
    eps = 1e-6
    for k in range(7):
        dq = np.zeros(7)
        dq[k] = eps
        T2 = m.fk(q + dq)
        v = ((T2[:3, :3] @ pt + T2[:3, 3]) - (T[:3, :3] @ pt + T[:3, 3])) / eps
        assert np.allclose(J[:3, k], v, atol=1e-4)


def test_moving_the_base_keeps_pybullet_and_pinocchio_together(robot, rng):
    """set_base places the URDF's root link frame (PyBullet's reset takes the centre of mass frame)."""
    T = make_pose(axis_angle_matrix([0, 0, 1], -1.1), [0.5, 0.4, 0.3])
    robot.set_base(T)
    q = robot.kin.random_q(rng)
    robot.set_arm(q)
    assert np.allclose(robot.fk(q), robot.pybullet_tool_pose(), atol=1e-6)


def test_pr2_elbow_pair_is_checked_on_the_real_meshes(pr2):
    """The upper arm's hull spans the elbow: bent within its limit, the hulls overlap the forearm while the
    real meshes do not (no collision); bent past the limit, the real meshes meet (a collision, named)."""
    d = self_collision_pairs(pr2.spec)
    assert ["r_forearm_link", "r_upper_arm_link"] in d["confirm_on_meshes"]
    chk = PyBulletArmChecker(pr2, [])
    ua, fa = pr2.link_index["r_upper_arm_link"], pr2.link_index["r_forearm_link"]

    def hull_depth(q):
        pr2.set_arm(q)
        return min((p[8] for p in pb.getClosestPoints(pr2.body, pr2.body, 0.0, ua, fa, physicsClientId=pr2.client)),
                   default=1.0)

    bent = np.array([-0.5, 0.3, -1.5, -2.3, 0.0, -0.6, 0.0])  # the elbow limit is -2.32 rad
    assert hull_depth(bent) < 0  # the hulls overlap ...
    assert not any({c.a, c.b} == {"pr2/r_upper_arm_link", "pr2/r_forearm_link"} for c in chk.contacts(bent))
    folded = bent.copy()
    folded[3] = -2.6  # past the limit: the forearm folds into the upper arm
    assert any({c.a, c.b} == {"pr2/r_upper_arm_link", "pr2/r_forearm_link"} for c in chk.contacts(folded))
    assert chk.in_collision(folded)


def test_physics_does_not_push_apart_hulls_that_only_overlap_falsely(pr2):
    """Execution runs physics in the checker's client: the confirmed pairs are switched off there, or the
    elbow's overlapping hulls would jam the arm."""
    chk = PyBulletArmChecker(pr2, [])
    ua, fa = pr2.link_index["r_upper_arm_link"], pr2.link_index["r_forearm_link"]
    bent = np.array([-0.5, 0.3, -1.5, -2.3, 0.0, -0.6, 0.0])

    def elbow_contacts():
        pr2.set_arm(bent)
        pb.performCollisionDetection(physicsClientId=pr2.client)
        return [c for c in pb.getContactPoints(pr2.body, pr2.body, physicsClientId=pr2.client)
                if {c[3], c[4]} == {ua, fa}]

    assert elbow_contacts() and not chk.in_collision(bent)
    chk.for_physics()
    assert not elbow_contacts()


def test_a_frozen_robot_has_only_arm_and_gripper_joints_and_the_same_link_poses(client):
    """Physics loads the robot with its held joints fixed at their values: every link must be where the
    movable robot puts it, with the held joints (the torso, a turned head) at those values."""
    spec = get_robot("pr2")
    held = {"torso_lift_joint": 0.21, "head_pan_joint": 0.7, "head_tilt_joint": -0.3}
    movable = Robot.load(client, spec, T_BASE, held)
    frozen = Robot.load(client, spec, T_BASE, held, freeze_held=True)
    keep = set(spec.arm_joints) | set(spec.gripper.joints)
    kinds = [pb.getJointInfo(frozen.body, j, physicsClientId=client) for j in
             range(pb.getNumJoints(frozen.body, physicsClientId=client))]
    assert {k[1].decode() for k in kinds if k[2] != pb.JOINT_FIXED} == keep
    q = np.array([-0.4, 0.3, -1.2, -1.1, 0.8, -0.9, 2.0])
    movable.set_arm(q)
    frozen.set_arm(q)
    for name in ("r_gripper_palm_link", "head_tilt_link", "l_forearm_link", "torso_lift_link"):
        j = movable.link_index[name]
        assert np.allclose(movable.link_pose(j), frozen.link_pose(j), atol=1e-6), name
    assert np.allclose(frozen.fk(q), movable.fk(q))


def test_the_attached_object_follows_the_arm_configuration_by_configuration(pr2, rng):
    """The tool pose is read without a second forward kinematics: it must be the pose of the configuration
    just set, never of the one before (Pinocchio's FK as the reference)."""
    obj = create_body(pr2.client, Body("obj", (box([0, 0, 0], [0.01, 0.01, 0.01]),), mass_kg=0.1), np.eye(4))
    T_tool_obj = make_pose(np.eye(3), [0.0, 0.02, 0.05])
    _, chk = _checker_with_box(pr2, [2.0, 2.0, 2.0], [0.01, 0.01, 0.01], obj, T_tool_obj)
    L = pr2.limits
    for q in rng.uniform(np.maximum(L.lower, -3.0), np.minimum(L.upper, 3.0), (30, len(L.lower))):
        chk.set_configuration(q)
        p, quat = pb.getBasePositionAndOrientation(obj, physicsClientId=pr2.client)
        T = pr2.fk(q) @ T_tool_obj
        assert np.allclose(p, T[:3, 3], atol=1e-6)
        assert np.allclose(pose_from_pq(np.array(p), np.array(quat))[:3, :3], T[:3, :3], atol=1e-6)



def test_the_object_alone_is_as_far_from_the_scene_as_with_the_arm_set(pr2, rng):
    """``object_clearance`` places the object by the arm model, without a joint reset: the same distance as
    the full query, whatever configuration the robot was left in."""
    q = np.array([-0.4, 0.2, -1.4, -1.2, 0.0, -0.6, 0.0])
    T_tool = pr2.fk(q)
    obj = create_body(pr2.client, Body("obj", (box([0, 0, 0], [0.01, 0.01, 0.01]),), mass_kg=0.1), T_tool)
    T_tool_obj = make_pose(np.eye(3), [0.0, 0.0, 0.0])
    wall_c = T_tool[:3, 3] + [0.0, 0.0, -0.12]  # a slab under the object
    _, chk = _checker_with_box(pr2, wall_c, [0.3, 0.3, 0.005], obj, T_tool_obj)
    for dq in rng.normal(0.0, 0.05, (20, 7)):
        qi = q + dq
        full = chk.clearances(qi, 0.3, None)[0]
        chk.set_configuration(q - dq)  # leave the arm elsewhere
        alone = chk.object_clearance(qi, 0.3)
        assert 0.0 < full < 0.3 and abs(alone - full) < 1e-6
