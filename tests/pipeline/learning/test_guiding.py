"""The feasible box of a guiding TSR (pipeline.learning.guiding)."""
import numpy as np
import pytest

from pipeline.learning.guiding import shrink_to_feasible


def _deletion_loop(Ccore, Cc, Cs, inside_ratio):
    """The paper's loop as written (Section 4.4): delete the connected sample farthest from the core box and
    recompute, until more than ``inside_ratio`` of the samples inside are kept connected, or the core box."""
    clo, chi = Ccore.min(axis=0), Ccore.max(axis=0)
    dcore = np.linalg.norm(np.maximum(clo - Cc, 0.0) + np.maximum(Cc - chi, 0.0), axis=1)
    order = list(np.argsort(-dcore, kind="stable"))
    keep = np.ones(len(Cc), dtype=bool)
    while True:
        pts = np.r_[Ccore, Cc[keep]]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if np.allclose(lo, clo) and np.allclose(hi, chi):
            return lo, hi
        inside = np.all((Cs >= lo - 1e-12) & (Cs <= hi + 1e-12), axis=1)
        inside_c = np.all((Cc[keep] >= lo - 1e-12) & (Cc[keep] <= hi + 1e-12), axis=1)
        if inside.sum() == 0 or inside_c.sum() / inside.sum() > inside_ratio:
            return lo, hi
        keep[order.pop(0)] = False


@pytest.mark.parametrize("seed", range(8))
def test_the_feasible_box_is_the_one_the_deletion_loop_stops_at(seed):
    """Connected samples near the core, colliding ones spread wider: the box found without re-scanning the
    samples per deletion is, to the bit, the loop's (including samples exactly on a box face)."""
    rng = np.random.default_rng(seed)
    Ccore = rng.normal(0.0, 0.01, (12, 6))
    Cc = rng.normal(0.0, 0.03 * (1 + seed % 3), (int(rng.integers(0, 200)), 6))
    Cfree_not_connected = rng.normal(0.0, 0.05, (int(rng.integers(0, 300)), 6))
    Cs = np.r_[Cc, Cfree_not_connected, rng.uniform(-0.2, 0.2, (400, 6))]
    if len(Cc):
        Cs[:5] = Cc[rng.integers(0, len(Cc), 5)]  # duplicates on the faces of the boxes
    ratio = [0.5, 0.2, 0.8, 0.95][seed % 4]
    lo, hi = shrink_to_feasible(Ccore, Cc, Cs, ratio)
    lo0, hi0 = _deletion_loop(Ccore, Cc, Cs, ratio)
    assert np.array_equal(lo, lo0) and np.array_equal(hi, hi0)


def test_with_no_connected_sample_the_box_is_the_core():
    Ccore = np.random.default_rng(0).normal(size=(5, 6))
    lo, hi = shrink_to_feasible(Ccore, np.zeros((0, 6)), np.zeros((0, 6)), 0.5)
    assert np.array_equal(lo, Ccore.min(axis=0)) and np.array_equal(hi, Ccore.max(axis=0))
