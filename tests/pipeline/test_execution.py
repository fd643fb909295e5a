"""Retiming limits and geometry, the release physics of one task, the video writer, run_task's failure record."""
import json

import numpy as np
import pybullet as pb
import pytest

from pipeline.errors import RetimingError
from pipeline.retiming import RetimeConfig, Trajectory, check_trajectory, retime

V = np.array([1.0, 1.5, 2.0])


def zigzag(n=8, seed=0):
    rng = np.random.default_rng(seed)
    return np.cumsum(np.r_[[np.zeros(3)], rng.uniform(-0.4, 0.4, (n - 1, 3))], axis=0)


def on_polyline(P, Q, tol=1e-6):
    """Distance of each sample in Q to the piecewise-linear path P."""
    d = np.full(len(Q), np.inf)
    for a, b in zip(P[:-1], P[1:]):
        ab = b - a
        t = np.clip(((Q - a) @ ab) / max(ab @ ab, 1e-18), 0, 1)
        d = np.minimum(d, np.linalg.norm(Q - (a + t[:, None] * ab), axis=1))
    return d


@pytest.mark.parametrize("retimer", ["toppra", "ruckig"])
def test_retimed_trajectories_respect_the_limits(retimer):
    P = zigzag()
    lo, hi = np.full(3, -5.0), np.full(3, 5.0)
    cfg = RetimeConfig(retimer=retimer, velocity_scale=1.0, accel_rad_s2=2.0, jerk_rad_s3=20.0)
    tr = retime(P, V, cfg, lower=lo, upper=hi, continuous=np.zeros(3, bool))
    rep = check_trajectory(tr, lo, hi, np.zeros(3, bool))
    assert rep.ok, rep.reason
    assert rep.max_ratio["velocity"] <= 1.001 and rep.max_ratio["acceleration"] <= 1.001
    assert np.allclose(tr.q[0], P[0], atol=1e-6) and np.allclose(tr.q[-1], P[-1], atol=1e-6)
    assert np.allclose(np.diff(tr.t), 1e-3, atol=1e-9) or np.diff(tr.t)[-1] <= 1e-3
    if retimer == "ruckig":
        assert rep.max_ratio["jerk"] <= 1.001
        assert on_polyline(P, tr.q).max() < 1e-6  # rest-to-rest phase-synchronized pieces: the exact lines


def test_toppra_spline_is_refined_until_it_stays_in_the_corridor():
    P = zigzag(6, seed=1)
    calls = []

    def corridor(q):  # within 2 mrad of the validated polyline
        d = on_polyline(P, q).max()
        calls.append(d)
        return d < 2e-3, f"{d:.4f} rad off the path"

    tr = retime(P, V, RetimeConfig(densify_rad=0.2), validate=corridor)
    assert calls and calls[-1] < 2e-3
    assert on_polyline(P, tr.q).max() < 2e-3
    assert len(tr.attempts) >= 1


def test_limit_check_catches_a_violation():
    t = np.arange(0, 1.001, 1e-3)
    q = np.c_[np.sin(3 * t), t, t]
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    tr = Trajectory(t, q, qd, qdd, "test", np.array([1.0, 2, 2]), np.array([20.0, 20, 20]))
    rep = check_trajectory(tr, np.full(3, -5.0), np.full(3, 5.0), np.zeros(3, bool))
    assert not rep.ok and "velocity" in rep.reason and rep.max_ratio["velocity"] > 2.9
    rep = check_trajectory(tr, np.full(3, -5.0), np.array([0.5, 5, 5]), np.zeros(3, bool))
    assert "position" in rep.reason


def test_retime_rejects_a_degenerate_path():
    with pytest.raises(RetimingError, match="two distinct"):
        retime(np.zeros((3, 3)), V)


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


def test_video_writer_round_trip(tmp_path):
    import imageio_ffmpeg

    from pipeline.video import H264, VideoWriter, compose_frame, h264_available, read_video
    from tasks import build_scene, get_task
    from tasks.render import render

    task = get_task("remove_nut")
    c = pb.connect(pb.DIRECT)
    try:
        build_scene(task, c, with_robot=True, for_rendering=True)
        main = render(c, task.camera, 160, 120)
        inset = render(c, task.close_camera, 64, 48)
    finally:
        pb.disconnect(c)
    w = VideoWriter(tmp_path / "v.mp4", 10, (160, 120))
    assert w.codec == H264 or not h264_available()
    for k in range(12):
        w.write(compose_frame(main, inset, [f"frame {k}"]))
    path = w.close()
    if w.codec == H264:  # what browsers play: H.264 in yuv420p, the index ahead of the data (+faststart)
        meta = next(imageio_ffmpeg.read_frames(str(path)))
        assert meta["codec"].startswith("h264") and "yuv420p" in meta["pix_fmt"], meta
        data = path.read_bytes()
        assert data.find(b"moov") < data.find(b"mdat")
    frames = read_video(path)
    assert len(frames) == 12
    assert all(f.shape == (120, 160, 3) for f in frames)
    assert frames[5].std() > 15  # not blank
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]  # the temporary file was renamed
    from mocap_io.atomic import umask_mode

    assert (path.stat().st_mode & 0o777) == umask_mode()  # like every other artefact, not mkstemp's 0600
    with pytest.raises(ValueError, match="frame of"):
        VideoWriter(tmp_path / "w.mp4", 10, (160, 120)).write(np.zeros((10, 10, 3), np.uint8))


def test_any_exception_in_a_stage_sets_failed_stage(tmp_path, monkeypatch):
    """Not only pipeline errors: a stage that fails with any exception is named in report.json, with a
    one-line reason, and the exception reaches the caller unchanged."""
    import pytest

    import pipeline.run
    from pipeline.run import RunConfig, run_task

    def broken(*args, **kwargs):
        raise RuntimeError("the reader broke\nsecond line")

    monkeypatch.setattr(pipeline.run, "load_demonstration", broken)
    with pytest.raises(RuntimeError, match="the reader broke"):
        run_task("remove_nut", tmp_path / "run", RunConfig(video=False), say=lambda line: None)
    rep = json.loads((tmp_path / "run" / "report.json").read_text())
    assert rep["failed_stage"] == "demonstration" and not rep["success"]
    assert rep["reason"] == "RuntimeError: the reader broke"


def test_a_run_that_penetrates_more_than_0_3_mm_is_never_a_success():
    from pipeline.execution import ExecConfig, ExecutionMetrics, _verdict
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
def insert_nut_trajectory():
    from pathlib import Path

    from pipeline.benchmarks.planning import learned_in, planned_trajectory
    from tasks import get_task

    task = get_task("insert_nut")
    root = Path(__file__).resolve().parents[2]
    return task, planned_trajectory(task, learned_in(task, root / "results" / "learned"), seed=0)


def test_compliance_takes_up_a_model_error_that_a_stiff_arm_cannot(insert_nut_trajectory):
    """The hub 1.5 mm off its model, sideways to the stud (more than the nut's 0.95 mm clearance): the stiff
    arm fails, the compliant one puts the nut on the stud, with the goal measured where the hub really is.
    (At 1 mm, the stiff arm's own give gets the nut of this plan on.)"""
    from pipeline.compliance import ComplianceConfig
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
