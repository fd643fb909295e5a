import os

import numpy as np
import pybullet as pb
import pytest


@pytest.fixture(scope="session", autouse=True)
def private_cache(tmp_path_factory):
    """The tests' stage, geometry and render caches live in a folder of this test session, never in the
    user's ``~/.cache`` (a test must not reuse a result an older version of the code left there)."""
    old = os.environ.get("XDG_CACHE_HOME")
    os.environ["XDG_CACHE_HOME"] = str(tmp_path_factory.mktemp("xdg_cache"))
    yield
    if old is None:
        os.environ.pop("XDG_CACHE_HOME", None)
    else:
        os.environ["XDG_CACHE_HOME"] = old


@pytest.fixture
def client():
    c = pb.connect(pb.DIRECT)
    yield c
    pb.disconnect(c)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def learned_dir(tmp_path_factory, private_cache):
    """``learned_dir(*tasks)``: a folder laid out as ``results/learned`` (``<task>/learned.json``), each task's
    constraints learned here from its own demonstration (seed 0, the stage cache of this session) on first
    use. The tests make their own constraints instead of reading a benchmark's output."""
    from pipeline.learning.cache import learned_for_task
    from tasks import get_task

    root = tmp_path_factory.mktemp("learned")

    def make(*task_names: str):
        for name in task_names:
            f = root / name / "learned.json"
            if not f.exists():
                f.parent.mkdir(parents=True, exist_ok=True)
                learned_for_task(get_task(name)).constraints.save(f)
        return root

    return make
