"""Two replays compared from their onsets: latency is not a difference, shape is."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.analysis.replay_comparison import onset_s, replay_difference


def swing(start_s: float, amplitude_m: float, rate_hz: float = 900.0):
    """A damped swing along x starting at `start_s`, y at a tenth of it; t from -1 to 6 s."""
    t = np.arange(-1.0, 6.0, 1.0 / rate_hz)
    u = np.clip(t - start_s, 0.0, None)
    x = amplitude_m * np.sin(2.0 * np.pi * 0.7 * u) * np.exp(-0.3 * u)
    return t, np.column_stack([x, 0.1 * x])


def test_the_same_swing_later_is_the_same_response():
    t1, p1 = swing(0.15, 0.034)
    t2, p2 = swing(0.80, 0.034)  # its process was scheduled 650 ms later
    diff = replay_difference(t1, p1, t2, p2, compared_s=3.5)
    assert diff.onsets_s[1] - diff.onsets_s[0] == pytest.approx(0.65, abs=0.01)
    assert diff.largest_m < 2e-4
    assert diff.swing_m == pytest.approx(0.034 * np.exp(-0.3 * 0.36), rel=0.05)


def test_a_smaller_swing_is_a_difference_on_each_axis():
    t1, p1 = swing(0.15, 0.034)
    t2, p2 = swing(0.15, 0.028)
    diff = replay_difference(t1, p1, t2, p2, compared_s=3.5)
    assert 3e-3 < diff.per_axis_m[0] < 6e-3  # about the 6 mm at the first peak, after aligning
    assert diff.per_axis_m[1] == pytest.approx(diff.per_axis_m[0] / 10, rel=0.3)
    assert diff.largest_m == max(diff.per_axis_m)


def test_a_run_that_ends_before_the_compared_span_is_refused():
    t1, p1 = swing(0.15, 0.034)
    t2, p2 = swing(0.15, 0.034)
    keep = t2 < 2.0
    with pytest.raises(ValueError, match="before the compared span ends"):
        replay_difference(t1, p1, t2[keep], p2[keep], compared_s=3.5)


def test_no_motion_has_no_onset():
    t = np.arange(-1.0, 5.0, 0.001)
    with pytest.raises(ValueError, match=r"never moved by 3\.0 mm"):
        onset_s(t, np.full_like(t, 0.3) + 1e-4 * np.sin(t))
