import json
from dataclasses import replace

import numpy as np
import pytest

import mocap_io
from mocap_io.transforms import matrix_to_rotvec
from pipeline.learning.demonstration import AlignConfig, align, load_demonstration
from pipeline.core.errors import DemonstrationError
from tasks import demo_path, demo_truth_path, get_task
from tasks.generators import noiseless_path


@pytest.mark.parametrize("name", ["remove_nut", "hang_tire"])
def test_filtered_aligned_demo_follows_the_true_motion(name):
    task = get_task(name)
    d = load_demonstration(task)
    truth = json.loads(demo_truth_path(name).read_text())
    t, P = noiseless_path(truth, "true_path")  # the hand's motion before the mocap's marker noise
    i = np.clip(np.searchsorted(t, d.times_s), 0, len(t) - 1)
    pe = np.linalg.norm(d.T_ref_obj[:, :3, 3] - P[i, :3, 3], axis=1)
    re = np.array([np.linalg.norm(matrix_to_rotvec(P[j, :3, :3].T @ d.T_ref_obj[k, :3, :3])) for k, j in enumerate(i)])
    assert np.median(pe) < 0.0004  # the filter removes most of the 0.3 mm marker noise
    assert pe.max() < 0.003  # and rounds off the brief (0.1 s) pushes against the stud
    assert np.degrees(np.median(re)) < 0.3 and np.degrees(re.max()) < 2.5  # the nut spins at ~2.5 rad/s
    # the reference frame (a stud of the hub) is placed right: the seated pose is where the task says
    assert np.linalg.norm(d.T_ref_obj[0, :3, 3] - task.T_ref_start[:3, 3]) < 0.002 or \
        np.linalg.norm(d.T_ref_obj[-1, :3, 3] - task.T_ref_goal[:3, 3]) < 0.002
    # idle ends trimmed, the passage time inside the kept span, on the CSV's own time axis
    assert d.times_s[0] > 0.3 and d.times_s[0] < truth["passage_time_s"] < d.times_s[-1] < t[-1] - 0.3
    assert len(d) == AlignConfig().n_poses and np.all(np.diff(d.times_s) > 0)


def test_clear_errors():
    task = get_task("remove_nut")
    take = mocap_io.read(demo_path("remove_nut"))
    with pytest.raises(DemonstrationError, match="no rigid body named 'wrench'.*bodies in the file: lug_nut, hub"):
        align(take, "wrench", "hub")
    ref = take.body("hub")
    early = replace(ref, valid=ref.times_s < 0.5)
    mov = take.body("lug_nut")
    late = replace(mov, valid=mov.valid & (mov.times_s > 1.0))
    t2 = replace(take, bodies={"lug_nut": late, "hub": early})
    with pytest.raises(DemonstrationError, match="do not overlap"):
        align(t2, "lug_nut", "hub", task.T_refbody_ref)
    short = replace(mov, valid=mov.valid & (mov.times_s < 0.05))
    with pytest.raises(DemonstrationError, match="at least 20 are needed"):
        align(replace(take, bodies={"lug_nut": short, "hub": ref}), "lug_nut", "hub")


@pytest.mark.parametrize("name,paper", [("insert_nut_lower_right", "insert_nut"), ("retrieve_cup_obstacle", "retrieve_cup")])
def test_transfer_variant_aligns_the_demo_in_its_recording_frame(name, paper):
    """The demo was recorded on stud 0 / compartment 0: in reference-frame coordinates it must be the same
    for the transfer variant as for its paper task (the constraints transfer through the frames)."""
    a = load_demonstration(get_task(name), acfg=AlignConfig(n_poses=30))
    b = load_demonstration(get_task(paper), acfg=AlignConfig(n_poses=30))
    assert np.allclose(a.T_ref_obj, b.T_ref_obj)
    goal = get_task(paper).T_ref_goal if paper == "insert_nut" else get_task(paper).T_ref_start
    end = a.T_ref_obj[-1] if paper == "insert_nut" else a.T_ref_obj[0]
    assert np.linalg.norm(end[:3, 3] - goal[:3, 3]) < 0.003


def test_the_grasp_is_measured_from_a_tracked_hand():
    """A hand body holding the object at a fixed pose (with marker noise): the grasp is that pose."""
    from scipy.spatial.transform import Rotation

    from mocap_io import RigidBodyTrack, Take, TakeMetadata
    from mocap_io.transforms import make_pose, pq_from_pose
    from pipeline.learning.demonstration import measure_grasp

    rng = np.random.default_rng(3)
    n = 300
    t = np.arange(n) / 120.0
    T_tool_obj = make_pose(Rotation.from_euler("xyz", [10, -70, 30], degrees=True).as_matrix(), [0.02, -0.01, 0.05])
    T_hand_tool = make_pose(Rotation.from_euler("z", 90, degrees=True).as_matrix(), [0.0, 0.0, 0.1])
    hand, obj = [], []
    for k in range(n):
        T_h = make_pose(Rotation.from_rotvec([0.3 * np.sin(t[k]), 0.2, t[k]]).as_matrix(), [0.5 + 0.1 * t[k], 0, 1])
        T_o = T_h @ T_hand_tool @ T_tool_obj
        T_o[:3, 3] += rng.normal(0, 0.0003, 3)
        hand.append(pq_from_pose(T_h))
        obj.append(pq_from_pose(T_o))

    def track(name, pq):
        P, Q = np.array([p for p, _ in pq]), np.array([q for _, q in pq])
        return RigidBodyTrack(name, np.arange(n), t, P, Q, np.ones(n, bool), np.full(n, np.nan))

    take = Take({"hand": track("hand", hand), "obj": track("obj", obj)}, TakeMetadata(format="test"))
    T = measure_grasp(take, "obj", "hand", np.eye(4), T_hand_tool, 0.0, t[-1])
    assert np.linalg.norm(T[:3, 3] - T_tool_obj[:3, 3]) < 2e-4
    assert np.degrees(Rotation.from_matrix(T[:3, :3].T @ T_tool_obj[:3, :3]).magnitude()) < 0.1
