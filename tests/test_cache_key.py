"""The learned-constraint cache key follows the content of every file learning can run."""
import shutil
from pathlib import Path

from pipeline.cache import code_hash as _code_hash
from pipeline.sources import import_closure

ROOT = Path(__file__).resolve().parents[1]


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
    files = {str(p.relative_to(ROOT)) for p in import_closure(("pipeline.learning", "pipeline.demonstration",
                                                                  "tasks"), ROOT)}
    assert {"mocap_io/motive.py", "mocap_io/_table.py", "tasks/task.py", "robots/pr2.py",
            "pipeline/segmentation.py"} <= files
    assert not any(f.startswith("pipeline/planning/") or f == "pipeline/video.py" for f in files)


def test_editing_the_planner_keeps_the_key(tmp_path):
    root = _copy(tmp_path)
    before = _code_hash(root)
    f = root / "pipeline" / "video.py"
    f.write_text(f.read_text() + "\n# an edit\n")
    assert _code_hash(root) == before
