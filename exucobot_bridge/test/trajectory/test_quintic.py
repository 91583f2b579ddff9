from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.trajectory.quintic import cubic_segment, quintic_segment

from .conftest import Sinusoid

finite = st.floats(-2.0, 2.0, allow_nan=False)
states = st.lists(finite, min_size=9, max_size=9)
durations = st.floats(0.003, 0.2)


def _eval(segment, t):
    out = [0.0] * 12
    segment.evaluate_into(t, out)
    return out


@settings(max_examples=200, deadline=None)
@given(start=states, end=states, duration=durations)
def test_quintic_segment_endpoints_match_both_states_exactly(start, end, duration):
    segment = quintic_segment(start, end, duration)
    at_start, at_end = _eval(segment, 0.0), _eval(segment, duration)
    for i in range(9):
        assert at_start[i] == pytest.approx(start[i], abs=1e-12)
        assert at_end[i] == pytest.approx(end[i], rel=1e-7, abs=1e-7)


@settings(max_examples=100, deadline=None)
@given(start=states, end=states, duration=durations, fraction=st.floats(0.05, 0.95))
def test_quintic_derivatives_agree_with_finite_differences(start, end, duration, fraction):
    segment = quintic_segment(start, end, duration)
    t, h = fraction * duration, 1e-6 * duration
    before, now, after = _eval(segment, t - h), _eval(segment, t), _eval(segment, t + h)
    for axis in range(3):
        for value, derivative in ((axis, 3 + axis), (3 + axis, 6 + axis), (6 + axis, 9 + axis)):
            fd = (after[value] - before[value]) / (2 * h)
            scale = max(abs(now[derivative]), 1.0 / duration**3)
            assert fd == pytest.approx(now[derivative], abs=1e-5 * scale)


@settings(max_examples=100, deadline=None)
@given(a=states, b=states, c=states, d1=durations, d2=durations)
def test_consecutive_quintic_segments_join_with_continuous_velocity_and_acceleration(
    a, b, c, d1, d2
):
    first, second = quintic_segment(a, b, d1), quintic_segment(b, c, d2)
    end_of_first, start_of_second = _eval(first, d1), _eval(second, 0.0)
    for i in range(9):
        assert end_of_first[i] == pytest.approx(start_of_second[i], rel=1e-7, abs=1e-7)


def test_cubic_segment_matches_position_and_velocity_but_not_acceleration():
    start = [0.0, 0, 0, 1.0, 0, 0, 5.0, 0, 0]
    end = [0.05, 0, 0, 0.0, 0, 0, -3.0, 0, 0]
    segment = cubic_segment(start, end, 0.05)
    s, e = _eval(segment, 0.0), _eval(segment, 0.05)
    assert (s[0], s[3]) == pytest.approx((0.0, 1.0))
    assert (e[0], e[3]) == pytest.approx((0.05, 0.0), abs=1e-12)
    assert s[6] != pytest.approx(5.0)  # the cubic ignores the sample accelerations
    assert e[9] == pytest.approx(s[9])  # constant jerk


def _max_error(samples_per_period: int, make) -> float:
    """Max |interpolated - reference| over one period of a unit-amplitude sinusoid."""
    wave = Sinusoid(amplitude_m=1.0, frequency_hz=1.0)
    period = 1.0 / samples_per_period
    worst = 0.0
    for k in range(samples_per_period):
        segment = make(wave.state(k * period), wave.state((k + 1) * period), period)
        for i in range(401):
            t = period * i / 400
            worst = max(worst, abs(_eval(segment, t)[0] - wave.state(k * period + t)[0]))
    return worst


def test_fig_3_14_three_samples_per_period_rebuild_a_sinusoid_far_better_than_one():
    # Thesis Fig. 3.14: one reference sample per period already gives the right frequency with
    # visible amplitude deviations; three per period make them invisible.
    one, three = _max_error(1, quintic_segment), _max_error(3, quintic_segment)
    assert 0.05 < one < 0.15  # measured 0.0914 of the amplitude
    assert three < 0.002  # measured 0.0015
    assert one / three > 50.0
    assert _max_error(3, cubic_segment) > 10 * three  # cubic: 0.040 at three samples


def test_quintic_extrapolates_past_its_end_with_the_same_polynomial():
    segment = quintic_segment([0.0] * 9, [0.01] + [0.0] * 8, 0.03)
    assert math.isfinite(_eval(segment, 0.031)[3])
