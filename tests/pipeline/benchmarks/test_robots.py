"""The benchmark with robots: every trial names its robot, rows from before robots were a column are the
PR2's, and the reports put the robots side by side while the paper's tables stay the PR2's."""
import io

import pandas as pd

from pipeline.benchmarks.paper import TRIALS_FILE, BenchmarkConfig, read_trials, trial_plan
from pipeline.benchmarks.report import robots_table, summary_frame, write_reports


def _rows(robot, task, times, status="success"):
    return [{"robot": robot, "task": task, "method": "cbirrt-guiding-pose", "seed": k, "status": status,
             "time_s": t, "timeout_s": 180.0, "check_time_s": t / 10, "clearance_time_s": t / 5,
             "projection_time_s": t / 5, "ik_time_s": t / 10, "collision_checks": 100, "check_cost_us": 50.0}
            for k, t in enumerate(times)]


def test_trial_plan_runs_every_task_for_every_robot():
    cfg = BenchmarkConfig(tasks=("remove_nut", "retrieve_cup"), methods=("cbirrt-guiding-pose",), trials=3,
                          robots=("pr2", "panda"))
    plan = trial_plan(cfg)
    assert len(plan) == 12 and len(set(plan)) == 12
    assert {r for *_, r in plan} == {"pr2", "panda"}
    assert trial_plan(BenchmarkConfig(tasks=("remove_nut",), methods=("cbirrt",), trials=1)) == [
        ("remove_nut", "cbirrt", 0, "pr2")]


def test_rows_without_a_robot_are_the_pr2s(tmp_path):
    old = pd.DataFrame(_rows("x", "remove_nut", [0.2, 0.3])).drop(columns=["robot"])
    buf = io.BytesIO()
    old.to_parquet(buf, index=False)
    (tmp_path / TRIALS_FILE).write_bytes(buf.getvalue())
    assert list(read_trials(tmp_path)["robot"]) == ["pr2", "pr2"]


def test_robots_side_by_side_and_the_paper_tables_stay_the_pr2s(tmp_path):
    df = pd.DataFrame(_rows("pr2", "remove_nut", [0.2, 0.4, 0.3]) + _rows("panda", "remove_nut", [0.1, 0.2])
                      + _rows("panda", "remove_nut", [180.0], status="failure"))
    s = summary_frame(df)
    assert set(zip(s["robot"], s["success"], s["n"])) == {("pr2", 3, 3), ("panda", 2, 3)}
    table = robots_table(s)
    assert "| remove_nut | 3/3 | 0.30 (0.30) | 2/3 | 0.15 (0.15) |" in table
    files = write_reports(df, tmp_path)
    assert "3/3" in open(files["table1"]).read() and "2/3" not in open(files["table1"]).read()
    assert "panda" in open(files["robots"]).read()
