"""The edge checker on the real PR2 in the nut-on-stud passage (0.95 mm bore clearance): an edge that the
split conservative advancement accepts has no penetration deeper than the validator's tolerance anywhere
along it (checked at a tenth of the validator's resolution), and edges into the stud are rejected."""
import numpy as np
import pytest


@pytest.fixture(scope="module")
def nut_problem(learned_dir):
    import pybullet as pb

    from pipeline.learning.learn import load_learned
    from pipeline.plan_stage import problem_for_task
    from tasks import build_scene, get_task

    task = get_task("insert_nut")
    learned = learned_dir("insert_nut") / "insert_nut" / "learned.json"
    client = pb.connect(pb.DIRECT)
    scene = build_scene(task, client, with_robot=True)
    yield problem_for_task(task, scene, load_learned(learned), np.random.default_rng(0))
    pb.disconnect(client)


def test_accepted_edges_in_the_passage_do_not_tunnel(nut_problem):
    from pipeline.planning import EdgeChecker

    prob = nut_problem
    ec = EdgeChecker(prob)
    q0 = prob.q_goals[0]  # the nut at the bottom of its stud
    assert not prob.checker.in_collision(q0)
    rng = np.random.default_rng(3)
    accepted = rejected = 0
    for sigma in [0.0003, 0.001, 0.003] * 10:
        q1 = q0 + rng.normal(0, sigma, q0.shape)
        free = ec.free(q0, q1)
        M = ec.motion_rates(q0, q1)[1]
        n = max(2, int(np.ceil(M / (ec.res / 10))))
        dense = any(prob.checker.in_collision(q0 + (q1 - q0) * k / n) for k in range(1, n + 1))
        if free:
            accepted += 1
            assert not dense, "an accepted edge penetrates the stud deeper than the validator's tolerance"
        else:
            rejected += 1
    assert accepted >= 3 and rejected >= 3, (accepted, rejected)  # the sample exercises both outcomes
