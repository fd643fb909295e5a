"""The committed demonstrations: Motive 1.23 files that look like a human demo and are reproducible."""
import json

import numpy as np
import pybullet as pb
import pytest

import mocap_io
from mocap_io.transforms import inv_pose
from tasks import PAPER_TASKS, build_scene, demo_path, demo_truth_path, get_task
from tasks.generators import DEMO_SEEDS, noiseless_path, passage_exit, synthesize_demo


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_committed_demo_matches_the_generator(name):
    take = mocap_io.read(demo_path(name))
    again = synthesize_demo(name, DEMO_SEEDS[name]).take
    for body, track in again.bodies.items():
        got = take.body(body)
        assert np.array_equal(got.valid, track.valid)
        v = track.valid
        assert np.allclose(got.positions_m[v], track.positions_m[v], atol=2e-6)  # written with 1 um resolution
        dots = np.abs(np.sum(got.quaternions_xyzw[v] * track.quaternions_xyzw[v], axis=1))
        assert np.all(dots > 1 - 1e-9)


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_demo_header_and_recording_properties(name):
    text = demo_path(name).read_text()
    head = text.splitlines()[0].split(",")
    assert head[:2] == ["Format Version", "1.23"]
    assert "Length Units" in head and head[head.index("Length Units") + 1] == "Millimeters"
    assert head[head.index("Export Frame Rate") + 1] == "120.000000"
    take = mocap_io.read(demo_path(name))
    task = get_task(name)
    mov, ref = take.body(task.mocap_moving_name), take.body(task.mocap_reference_name)
    # occlusion gaps: several, 3-30 frames each, never filled in
    runs, run = [], 0
    for v in mov.valid:
        if not v:
            run += 1
        elif run:
            runs.append(run)
            run = 0
    assert len(runs) >= 3 and min(runs) >= 3 and max(runs) <= 30
    assert np.all(np.isnan(mov.positions_m[~mov.valid]))
    # the reference body is tracked, static and noisy (~0.3 mm)
    sd = np.nanstd(ref.positions_m, axis=0)
    assert np.all((sd > 0.0001) & (sd < 0.001))
    # Y-up mocap world: after import (Y-up -> Z-up) the hub/shelf stands upright in Z
    Tr = ref.poses()[ref.valid][0]
    truth = json.loads(demo_truth_path(name).read_text())
    assert np.allclose(Tr[:3, :3], np.array(truth["T_mocapZup_refbody"])[:3, :3], atol=0.01)


def _hand_motion(name):
    """Measured object poses in the reference frame, minus the generator's noiseless path."""
    take = mocap_io.read(demo_path(name))
    task = get_task(name)
    truth = json.loads(demo_truth_path(name).read_text())
    t, T_ref_path = noiseless_path(truth)
    T_mocap_ref = np.array(truth["T_mocapZup_refbody"]) @ np.array(truth["T_refbody_ref"])
    mov = take.body(task.mocap_moving_name)
    T_meas = np.einsum("ij,njk->nik", inv_pose(T_mocap_ref), mov.poses())
    return t, T_ref_path, T_meas, mov.valid, truth


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_demo_looks_like_a_human_hand(name):
    t, T_path, T_meas, valid, truth = _hand_motion(name)
    d = T_meas[valid, :3, 3] - T_path[valid, :3, 3]
    assert np.median(np.linalg.norm(d, axis=1)) < 0.001  # sub-millimetre tremor, drift and noise
    # tremor: the residual's spectrum has a peak in 8-12 Hz beyond the white marker noise
    x = np.interp(t, t[valid], d[:, 0]) - np.interp(t, t[valid], d[:, 0]).mean()
    f = np.fft.rfftfreq(len(x), t[1] - t[0])
    P = np.abs(np.fft.rfft(x)) ** 2
    band = (f > 8) & (f < 12)
    white = (f > 25) & (f < 55)
    assert P[band].max() > 20 * np.median(P[white])
    # uneven speed with pauses: the noiseless path stands still for several separate stretches
    speed = np.linalg.norm(np.diff(T_path[:, :3, 3], axis=0), axis=1) / (t[1] - t[0])
    still = speed < 1e-4
    n_pauses = int(np.sum(still[1:] & ~still[:-1]))
    assert n_pauses >= 2
    assert speed.max() > 0.05
    # the passage time is where the noiseless path crosses the passage mouth
    task = get_task(name)
    free = passage_exit(task).is_free(T_path)
    k = int(np.argmin(np.abs(t - truth["passage_time_s"])))
    assert free[max(k - 2, 0)] != free[min(k + 2, len(t) - 1)]


@pytest.mark.parametrize("name", PAPER_TASKS)
def test_a_few_demonstrated_poses_are_slightly_in_collision(name):
    _, T_path, T_meas, valid, truth = _hand_motion(name)
    task = get_task(name)
    client = pb.connect(pb.DIRECT)
    try:
        scene = build_scene(task, client)
        Tw = task.T_world_ref
        idx = np.flatnonzero(valid)[::2]
        depth = np.array([scene.object_penetration(Tw @ T_meas[i]) for i in idx])
        clean = np.array([scene.object_penetration(Tw @ T_path[i]) for i in idx])
    finally:
        pb.disconnect(client)
    assert np.all(clean < 1e-4), "the noiseless path itself must be collision-free"
    frac = np.mean(depth > 1e-4)
    assert 0.0 < frac < 0.1, f"{frac:.1%} of the demonstrated poses collide"
    assert depth.max() < 0.0015  # slightly: sub-millimetre to ~1 mm


def test_same_seed_same_demo_different_seed_different_demo():
    a = synthesize_demo("remove_nut", 1).take.body("lug_nut")
    b = synthesize_demo("remove_nut", 1).take.body("lug_nut")
    c = synthesize_demo("remove_nut", 2).take.body("lug_nut")
    assert np.array_equal(a.positions_m, b.positions_m, equal_nan=True)
    assert len(a.times_s) != len(c.times_s) or not np.allclose(a.positions_m, c.positions_m, equal_nan=True)


def test_transfer_tasks_use_their_paper_task_demo():
    assert demo_path("insert_nut_lower_right") == demo_path("insert_nut")
    with pytest.raises(ValueError, match="transfer task"):
        synthesize_demo("remove_nut_obstacle", 0)
