"""The keyed disk cache (:mod:`pipeline.core.diskcache`): keys by value, not by place; a result is made once."""
import numpy as np

from pipeline.core.diskcache import DiskCache, digest


def test_the_key_follows_the_values_and_their_framing():
    a = np.arange(6.0).reshape(2, 3)
    assert digest(a, "x", 1.5) == digest(a.copy(), "x", 1.5)
    assert digest(a) != digest(a.reshape(3, 2)) != digest(a.astype(np.float32))  # shape and dtype count
    assert digest("ab", "c") != digest("a", "bc") and digest(b"1") != digest("1")
    assert digest([1, 2], 3) != digest([1, 2, 3])


def test_a_result_is_made_once_then_found(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    cache = DiskCache("things", ".txt")
    made = []

    def make(path):
        made.append(path)
        path.write_text("result")

    p1, hit1 = cache.fetch(digest("input"), make, name="thing")
    p2, hit2 = cache.fetch(digest("input"), make, name="thing")
    assert (hit1, hit2) == (False, True) and p1 == p2 and made == [p1]
    assert p1.parent == tmp_path / "lfd_narrow_passages" / "things" and p1.name.startswith("thing_")
    assert p1.read_text() == "result"
