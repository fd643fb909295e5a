import pytest

from pipeline.benchmarks.cli.main_command import main
from pipeline.benchmarks.main_command import run_once


def test_a_failing_command_is_reported_with_its_exit_code(tmp_path):
    """The timing harness runs the real script in a new process and reads its report: an unknown task exits
    2 and leaves no report, which the row says."""
    r = run_once("no_such_task", tmp_path / "cache", tmp_path / "out")
    assert r["exit_code"] == 2 and not r["success"] and r["timings_s"] == {}
    assert "no_such_task" in r["stderr_tail"]


def test_the_benchmark_rejects_an_unknown_task(tmp_path):
    with pytest.raises(SystemExit) as e:
        main(["--task", "no_such_task", "--out", str(tmp_path / "m.json")])
    assert e.value.code == 2 and not (tmp_path / "m.json").exists()
