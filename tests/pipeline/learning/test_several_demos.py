"""Learning from several demonstrations: the pose constraint keeps only the bounds every one supports, each
demonstration gives its own guiding chain, and the planner takes the chain that goes where the task goes."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pipeline.learning.cache import LearnSettings
from pipeline.learning.demonstration import AlignConfig, load_demonstration
from pipeline.learning.learn import LearnConfig, learn, load_learned
from pipeline.learning.pose_constraint import RVDConfig
from pipeline.plan_stage import nearest_chain
from tasks import resolve_task
from tasks.task_file import TaskFileError, load_task_file

BEYOND = str(Path(__file__).resolve().parents[3] / "tasks" / "beyond")
FAST = LearnConfig(exploration=replace(LearnConfig().exploration, n_total_max=40, n_feasible_max=20, n_workers=1),
                   rvd=RVDConfig(max_failures=150))


def _learn_both(path: str, seed: int = 0):
    task = resolve_task(path)
    acfg = AlignConfig(n_poses=80)
    first = load_demonstration(task, acfg=acfg)
    more = tuple(load_demonstration(task, spec=s, acfg=acfg) for s in task.more_demos)
    one = learn(task.learn_task, first, FAST, np.random.default_rng(seed))
    two = learn(task.learn_task, first, FAST, np.random.default_rng(seed), more=more)
    return task, one, two


def test_a_second_demonstration_that_spins_the_wheel_removes_the_spurious_bound():
    """unhang_tire and its second take, which turns the wheel 75 deg about its axle while carrying it: one
    demonstration bounds every angle and refuses the goal turned 60 deg; the two bound one angle fewer, and
    the spun goal and every demonstrated orientation of both lie inside."""
    task, one, two = _learn_both(f"{BEYOND}/unhang_tire_spun/two_demos.toml")
    bounded = [int(np.isfinite(L.pose_constraint_world.Bw[3:]).all(axis=1).sum()) for L in (one, two)]
    assert bounded[0] == 3 and bounded[1] == 2, bounded
    assert not one.pose_constraint_world.contains(task.T_world_goal, 1e-3)
    assert two.pose_constraint_world.contains(task.T_world_goal, 1e-3)
    for chain in two.chains():
        T = np.einsum("ij,njk->nik", task.T_world_ref, chain.T_ref_obj)
        assert two.pose_constraint_world.contains_many(T, 1e-6).all()
    assert len(two.alternatives) == 1 and two.alternatives[0].source.endswith("demo_spun.csv")


def test_two_upright_cup_demonstrations_keep_the_cup_upright():
    """retrieve_cup and a take that carries the cup out to the other side, upright: the tilt bounds stay
    (roll and pitch within a few degrees); only the turn about the vertical is freed."""
    _, one, two = _learn_both(f"{BEYOND}/retrieve_cup_other_side/two_demos.toml")
    for L in (one, two):
        B = L.pose_constraint_world.Bw[3:]
        tilt = [k for k in range(3) if np.isfinite(B[k]).all() and B[k, 1] - B[k, 0] < np.radians(10)]
        assert len(tilt) == 2, B


def test_the_planner_takes_the_chain_of_the_demonstration_that_went_where_the_task_goes(tmp_path):
    """hang_tire with a second take one stud further round: the next-stud task plans on the second chain,
    hang_tire's own goal on the first; the chains survive a save and a load."""
    task, _, two = _learn_both(f"{BEYOND}/hang_tire_next_stud/two_demos.toml")
    assert nearest_chain(task, two).source.endswith("demo_next_stud.csv")
    assert nearest_chain(resolve_task("hang_tire"), two).source == two.chains()[0].source
    two.save(tmp_path / "learned.json")
    back = load_learned(tmp_path / "learned.json")
    assert len(back.alternatives) == 1
    a, b = back.alternatives[0], two.alternatives[0]
    assert a.source == b.source and np.array_equal(a.T_ref_obj, b.T_ref_obj)
    assert all(np.array_equal(x[1].Bw, y[1].Bw) for x, y in zip(a.guiding_ref, b.guiding_ref) if x[1] is not None)


def test_more_demonstrations_change_the_cache_key_and_are_read_from_the_task_file(tmp_path):
    from pipeline.learning.cache import cache_key
    one, two = resolve_task(f"{BEYOND}/unhang_tire_spun/task.toml"), resolve_task(f"{BEYOND}/unhang_tire_spun/two_demos.toml")
    assert one.more_demos == () and [s.path.name for s in two.more_demos] == ["demo_spun.csv"]
    assert two.more_demos[0].moving_body == "wheel" and len(two.demos) == 2
    f = one.learn_task.demo.path
    s = LearnSettings()
    assert cache_key(f, one.learn_task, s) != cache_key(f, one.learn_task, s, [two.more_demos[0].path])
    bad = tmp_path / "bad.toml"
    text = (resolve_task(f"{BEYOND}/unhang_tire_spun/two_demos.toml").source.read_text()
            .replace("../../", str(resolve_task("unhang_tire").source.parents[1]) + "/"))
    bad.write_text(text.replace('demo_spun.csv" }', 'nothere.csv" }'))
    with pytest.raises(TaskFileError, match=r"\[demo.more.0\] file: demonstration .*nothere.csv does not exist"):
        load_task_file(bad)
    bad.write_text(text.replace('more = [{ file = "../../unhang_tire/demo_spun.csv" }]'.replace("../../", str(
        resolve_task("unhang_tire").source.parents[1]) + "/"), 'more = ["demo_spun.csv"]'))
    with pytest.raises(TaskFileError, match=r"\[demo\] more: entry 0 must be a table"):
        load_task_file(bad)
