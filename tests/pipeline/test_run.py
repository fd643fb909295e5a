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
