"""The run (:mod:`pipeline.run`): a stage that fails with any exception is named in report.json."""
import json

import pytest


def test_any_exception_in_a_stage_sets_failed_stage(tmp_path, monkeypatch):
    """Not only pipeline errors: a stage that fails with any exception is named in report.json, with a
    one-line reason, and the exception reaches the caller unchanged."""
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


def test_the_motion_is_reported_beside_the_demonstration():
    """Durations and the object's path lengths: a robot path of 0.3 m (a 0.1 m detour) in 4 s beside a
    straight 0.2 m demonstration of 8 s."""
    from types import SimpleNamespace

    import numpy as np

    from mocap_io.transforms import translation
    from pipeline.run import motion_beside_demo, path_length_m
    demo = np.array([translation([x, 0.0, 0.0]) for x in np.linspace(0.0, 0.2, 21)])
    robot = np.array([translation(p) for p in ([0, 0, 0], [0.1, 0.05, 0], [0.2, 0, 0])])
    assert path_length_m(demo) == pytest.approx(0.2) and path_length_m(demo[:1]) == 0.0
    m = motion_beside_demo(SimpleNamespace(times_s=np.linspace(1.0, 9.0, 21), T_ref_obj=demo), 4.0, robot)
    assert m["trajectory_s"] == 4.0 and m["demo_duration_s"] == 8.0 and m["duration_ratio"] == 0.5
    assert m["object_path_m"] == pytest.approx(2 * np.hypot(0.1, 0.05), abs=1e-4) and m["demo_path_m"] == 0.2
    assert m["path_ratio"] == pytest.approx(m["object_path_m"] / 0.2, abs=1e-3)


def test_the_retimed_corridor_keeps_only_what_every_edge_kept():
    """A path that keeps the pose constraint only in the passage (or a race won without it) gives the
    retimed path no pose constraint to keep; one that kept it everywhere keeps it."""
    from pipeline.run import kept_on_every_edge
    pose, tilt, tsr = object(), object(), object()
    assert kept_on_every_edge((pose,), [(pose, tsr), (pose,), (pose, tsr)]) == (pose,)
    assert kept_on_every_edge((pose,), [(pose, tsr), (tilt,), (tilt,)]) == ()
    assert kept_on_every_edge((pose, tilt), [(pose, tilt), (tilt,)]) == (tilt,)
    assert kept_on_every_edge((pose,), None) == () and kept_on_every_edge((pose,), []) == ()
