"""The follower alone (trajectory/follower.py): on a reference within its limits it is on the
reference; on one beyond them it stays within the limits and never beyond the range."""

from __future__ import annotations

import math

import numpy as np

from exucobot_bridge.trajectory.follower import (
    AxisLimits,
    TimeOptimalFollower,
    WindowedReferenceRange,
)

TICK_S = 0.001
LIMITS = AxisLimits((1.0, 1.0, 1.0), (10.0, 10.0, 10.0), (5000.0, 5000.0, 5000.0))


def sine(t: float, amplitude_m: float, omega: float) -> list[float]:
    s, c = math.sin(omega * t), math.cos(omega * t)
    return [0.3, amplitude_m * s, 0.5, 0.0, amplitude_m * omega * c, 0.0,
            0.0, -amplitude_m * omega * omega * s, 0.0]


def play(amplitude_m: float, omega: float, ticks: int) -> tuple[np.ndarray, np.ndarray]:
    follower = TimeOptimalFollower(TICK_S, LIMITS)
    start = sine(0.0, amplitude_m, omega)
    follower.reset([*start[0:3], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # at rest on it
    window = WindowedReferenceRange(start, 1.0, TICK_S)
    states, refs = [], []
    for k in range(ticks):  # the reference at the present state's time; the state one tick on
        ref = sine(k * TICK_S, amplitude_m, omega)
        window.include(ref)
        states.append(list(follower.step(ref, window)))
        refs.append(ref)
    return np.array(states), np.array(refs)


def test_a_reference_within_the_limits_is_followed_on_it():
    states, refs = play(0.02, 5.0, 2000)  # 0.1 m/s, 0.5 m/s²: well within
    # from rest it joins the moving reference within 50 ms, then stays on it: each step's
    # state is one tick on, where the reference it was given goes next
    joined = slice(50, None)
    assert np.abs(states[:-1][joined, 0:3] - refs[1:][joined, 0:3]).max() < 1e-6


def test_a_reference_beyond_the_limits_is_followed_within_them_and_within_its_range():
    states, refs = play(0.05, 25.0, 3000)  # 1.25 m/s, 31 m/s²: beyond both
    v = states[:, 4]
    a = states[:, 7]
    assert np.abs(v).max() <= 1.0 + 1e-6
    assert np.abs(a).max() <= 10.0 + 1e-6
    assert states[:, 1].max() <= refs[:, 1].max() + 1e-5
    assert states[:, 1].min() >= refs[:, 1].min() - 1e-5
    # it gives up amplitude rather than lag behind a full swing: it still swings
    assert states[:, 1].max() - states[:, 1].min() > 0.02


def test_the_window_forgets_what_left_it():
    window = WindowedReferenceRange([0.0, 0.0, 0.0], 0.005, TICK_S)
    window.include([1.0, -1.0, 0.0])
    for _ in range(5):
        window.include([0.5, 0.0, 0.0])
    assert window.hi == [0.5, 0.0, 0.0] and window.lo == [0.5, 0.0, 0.0]
