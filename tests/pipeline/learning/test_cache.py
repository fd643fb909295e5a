"""The learned-constraint cache key follows the content of every file learning can run."""
import shutil
from pathlib import Path

from pipeline.learning.cache import code_hash as _code_hash
from pipeline.core.sources import import_closure

ROOT = Path(__file__).resolve().parents[3]


def _copy(tmp_path):
    for pkg in ("mocap_io", "robots", "tasks", "pipeline"):
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.csv"))
    return tmp_path


def test_editing_the_mocap_transforms_changes_the_key(tmp_path):
    root = _copy(tmp_path)
    before = _code_hash(root)
    assert before == _code_hash(ROOT)  # the copy hashes as the tree it copies
    f = root / "mocap_io" / "transforms.py"
    f.write_text(f.read_text() + "\n# an edit\n")
    assert _code_hash(root) != before


def test_the_closure_holds_the_readers_and_not_the_planner():
    files = {str(p.relative_to(ROOT)) for p in import_closure(("pipeline.learning.learn", "pipeline.learning.demonstration",
                                                                  "tasks"), ROOT)}
    assert {"mocap_io/motive.py", "mocap_io/_table.py", "tasks/task.py", "robots/robot.py", "robots/kinematics.py",
            "pipeline/learning/segmentation.py"} <= files
    assert not any(f.startswith("pipeline/planning/") or f == "pipeline/execution/video.py" for f in files)


def test_editing_the_planner_keeps_the_key(tmp_path):
    root = _copy(tmp_path)
    before = _code_hash(root)
    f = root / "pipeline" / "execution" / "video.py"
    f.write_text(f.read_text() + "\n# an edit\n")
    assert _code_hash(root) == before


def test_the_cache_reuses_relearns_and_learns_once_for_concurrent_runs(tmp_path, monkeypatch):
    """A second call with the same key reuses the file; ``fresh`` or another seed learns again; two runs
    asking at once for the same key learn once (the second waits on the key's lock, then reuses)."""
    import threading
    import time

    import pipeline.learning.cache as cache
    from pipeline.learning.learn import load_learned
    from tasks import get_task

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    known = load_learned(ROOT / "tests" / "data" / "learned" / "hang_tire_seed1.json")
    calls = []

    def fake_learn(task, demo, cfg, rng, progress=None, more=()):
        calls.append(int(rng.integers(1 << 30)))
        time.sleep(0.3)  # long enough for the second thread to ask meanwhile
        return known

    monkeypatch.setattr(cache, "learn", fake_learn)
    task = get_task("hang_tire")
    demo_file = ROOT / "tasks" / "hang_tire" / "demo.csv"
    got, errors = [], []

    def ask():
        try:
            got.append(cache.cached_learn(task, None, demo_file))
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=ask) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    assert len(calls) == 1 and sorted(g.how.split()[0] for g in got) == ["learned", "reused"]
    assert got[0].file == got[1].file and got[0].file.exists()
    again = cache.cached_learn(task, None, demo_file)
    assert again.how.startswith("reused") and len(calls) == 1
    assert cache.cached_learn(task, None, demo_file, cache.LearnSettings(fresh=True)).how.startswith("learned")
    other = cache.cached_learn(task, None, demo_file, cache.LearnSettings(seed=1))
    assert other.how.startswith("learned") and other.file != got[0].file and len(calls) == 3
