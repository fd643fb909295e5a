"""The before/after comparison (:mod:`pipeline.benchmarks.behaviour`) finds a difference where there is one,
and only there."""
import json
import shutil

import pandas as pd

from pipeline.benchmarks.behaviour import compare_runs


def _run(d, sha="a1", ratio=0.5, goal=0.0, plan_s=0.1):
    (d / "learned" / "remove_nut").mkdir(parents=True)
    (d / "learned" / "remove_nut" / "learned.json").write_text(json.dumps(
        {"task": "remove_nut", "ratios": [ratio, 1.0], "meta": {"n_checks": plan_s}, "timings_s": {"total": plan_s}}))
    (d / "bench").mkdir()
    pd.DataFrame([{"robot": "pr2", "task": "remove_nut", "method": "m", "seed": s, "path_sha": f"{sha}{s}",
                   "status": "success"} for s in range(3)]).to_parquet(d / "bench" / "trials.parquet")
    (d / "exec.csv").write_text("robot,task,seed,retimer,success,plan_s,goal_error_mm,commit\n"
                                f"pr2,remove_nut,0,toppra,True,{plan_s},{goal},abc\n")
    return d


def test_the_same_behaviour_with_other_timings(tmp_path):
    r = compare_runs(_run(tmp_path / "a"), _run(tmp_path / "b", plan_s=0.3))
    assert r["same"] and r["planning"]["identical_paths"] == 3


def test_a_difference_is_named_where_it_is(tmp_path):
    a = _run(tmp_path / "a")
    r = compare_runs(a, _run(tmp_path / "b", ratio=0.6))
    assert not r["same"] and r["learned"]["remove_nut"] == "differs in ratios"
    r = compare_runs(a, _run(tmp_path / "c", sha="b2"))
    assert not r["same"] and r["planning"]["identical_paths"] == 0 and len(r["planning"]["differing"]) == 3
    r = compare_runs(a, _run(tmp_path / "d", goal=0.01))
    assert not r["same"] and r["execution"]["pr2 remove_nut 0 toppra"] == "differs in goal_error_mm"
    shutil.rmtree(tmp_path / "d" / "learned" / "remove_nut")
    (tmp_path / "d" / "learned").mkdir(exist_ok=True)
    assert compare_runs(a, tmp_path / "d")["learned"]["remove_nut"] == "missing after"
