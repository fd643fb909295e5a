"""The plots' time axis: a take on a wall clock (a bag's header stamps) is shown from its first pose."""
import numpy as np

from pipeline.outputs.plots import _clock


def test_wall_clock_take_is_plotted_from_its_first_pose():
    t = 1.7e9 + np.array([0.5, 0.6, 0.9])
    shown, t0, label = _clock(t)
    np.testing.assert_allclose(shown, [0.0, 0.1, 0.4], atol=1e-6)
    assert t0 == t[0]
    assert "1700000000.500" in label


def test_take_clock_from_zero_is_plotted_as_it_is():
    t = np.array([0.0, 0.01, 2.5])
    shown, t0, label = _clock(t)
    np.testing.assert_array_equal(shown, t)
    assert t0 == 0.0 and label == "time on the demonstration's clock (s)"
