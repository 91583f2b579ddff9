from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.limit_guard import (
    LimitGuard,
    backward_euler_peaks,
    within_limits,
)
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA

wish = st.floats(-5.0, 5.0, allow_nan=False)
twists = st.lists(st.tuples(wish, wish, wish, wish, wish, wish), min_size=1, max_size=300)


def _run(guard: LimitGuard, wishes) -> np.ndarray:
    out = np.zeros((len(wishes), 6))
    for i, w in enumerate(wishes):
        guard.limit(*w)
        out[i] = guard.command
    return out


@settings(max_examples=150, deadline=None)
@given(wishes=twists, robot=st.sampled_from([PANDA, FR3]))
def test_no_wish_sequence_produces_a_command_the_robot_would_reject(wishes, robot):
    guard = LimitGuard(robot, 0.001, limit_scale=0.95)
    assert within_limits(backward_euler_peaks(_run(guard, wishes)), robot)


@settings(max_examples=50, deadline=None)
@given(direction=st.tuples(wish, wish, wish).filter(lambda d: np.linalg.norm(d) > 0.1))
def test_a_step_to_a_huge_velocity_saturates_at_the_scaled_limits_without_violating(direction):
    guard = LimitGuard(PANDA, 0.001, limit_scale=0.95)
    target = 10.0 * np.asarray(direction) / np.linalg.norm(direction)
    commands = _run(guard, [(*target, 0.0, 0.0, 0.0)] * 400)
    peaks = backward_euler_peaks(commands)
    assert peaks["translation_velocity"] <= 0.95 * 1.7 + 1e-9
    assert peaks["translation_velocity"] > 0.9 * 1.7  # it does get there
    assert peaks["translation_acceleration"] <= 0.95 * 13.0 + 1e-9
    assert peaks["translation_jerk"] <= 0.95 * 6500.0 + 1e-6
    assert guard.clamps == 400


def test_a_feasible_wish_passes_unchanged_and_is_not_counted():
    guard = LimitGuard(PANDA)
    for k in range(100):
        assert not guard.limit(0.001 * k, 0.0, 0.0)
        assert guard.command[0] == pytest.approx(0.001 * k)
    assert guard.clamps == 0


def test_every_clamp_is_counted_by_kind():
    guard = LimitGuard(PANDA)
    guard.limit(1.0, 0.0, 0.0)  # 1 m/s in 1 ms: jerk clamp (and nothing else)
    assert (guard.clamps, guard.clamps_jerk) == (1, 1)


def test_rotation_is_held_at_zero_unless_asked_and_limited_like_translation():
    guard = LimitGuard(PANDA)
    commands = _run(guard, [(0.0, 0.0, 0.0, 0.0, 0.0, 100.0)] * 200)
    peaks = backward_euler_peaks(commands)
    assert peaks["rotation_velocity"] <= 2.5 and peaks["rotation_jerk"] <= 12500.0
    assert peaks["translation_velocity"] == 0.0


def test_the_guard_brakes_in_time_before_the_velocity_limit():
    # the wish accelerates at 13 m/s² towards 5 m/s; the guard must start braking early
    # (limit_scale just below 1: at exactly 1.0 rounding alone gives 13.00000000000001 m/s²)
    guard = LimitGuard(PANDA, limit_scale=0.999)
    wishes = [(min(5.0, 13.0 * 0.001 * k), 0.0, 0.0, 0.0, 0.0, 0.0) for k in range(1, 400)]
    peaks = backward_euler_peaks(_run(guard, wishes))
    assert within_limits(peaks, PANDA)
    assert peaks["translation_velocity"] > 0.99 * 1.7


def test_limit_scale_outside_0_1_is_a_config_error():
    with pytest.raises(ConfigError, match=r"limit_scale must be in \(0, 1\]"):
        LimitGuard(PANDA, limit_scale=1.5)


def test_backward_euler_peaks_flag_a_command_jump_the_robot_rejects():
    commands = np.zeros((3, 6))
    commands[1, 0] = 0.01  # up by 10 m/s² for one 1 ms step, then down again
    peaks = backward_euler_peaks(commands)
    assert peaks["translation_acceleration"] == pytest.approx(10.0)
    assert peaks["translation_jerk"] == pytest.approx(20000.0)
    assert not within_limits(peaks, PANDA)


def test_braking_from_the_velocity_limit_is_not_held_back():
    """At the scaled velocity limit a deceleration ramp (jerk within the limit) passes
    unclamped: braking against v costs no velocity room (limit_guard's viability condition).
    The looser |v| + |a|²/(2J) clamped it and left the stop late at its start."""
    guard = LimitGuard(PANDA, 0.001, limit_scale=1.0)
    v, a = PANDA.translation_velocity_m_s, 0.0
    guard.command[0] = v
    jerk = 0.9 * PANDA.translation_jerk_m_s3
    for _ in range(1500):
        a = max(a - jerk * 1e-3, -0.9 * PANDA.translation_acceleration_m_s2)
        v = max(v + a * 1e-3, 0.0)
        if v == 0.0:
            break
        assert not guard.limit(v, 0.0, 0.0), (v, a, guard.command[0])
    assert guard.clamps == 0


@settings(max_examples=100, deadline=None)
@given(wishes=twists, widened=st.floats(2.0, 12.0), widened_ticks=st.integers(0, 300))
def test_a_widened_then_narrowed_acceleration_never_breaks_jerk_or_the_widened_limit(
        wishes, widened, widened_ticks):
    """A stop's widened acceleration limit, then narrowing back: every command within the
    widened acceleration, the profile's jerk and velocity; once narrowed, within the profile's
    acceleration again (at the jerk limit, never a step)."""
    guard = LimitGuard(PANDA, 0.001, limit_scale=0.95)
    narrow = 0.95 * PANDA.translation_acceleration_m_s2
    guard.widen_translation_acceleration(widened)
    out = np.zeros((len(wishes), 6))
    back_at = None
    for i, w in enumerate(wishes):
        if i >= widened_ticks and back_at is None and guard.narrow_translation_acceleration():
            back_at = i
        guard.limit(*w)
        out[i] = guard.command
    peaks = backward_euler_peaks(out)
    assert peaks["translation_acceleration"] <= max(widened, narrow) * (1 + 1e-9)
    assert peaks["translation_jerk"] <= 0.95 * PANDA.translation_jerk_m_s3 * (1 + 1e-9)
    assert peaks["translation_velocity"] <= 0.95 * PANDA.translation_velocity_m_s * (1 + 1e-9)
    if back_at is not None and back_at + 1 < len(out):
        after = backward_euler_peaks(out[back_at:], initial_twist=out[back_at - 1]
                                     if back_at else None)
        assert after["translation_acceleration"] <= narrow * (1 + 1e-9)
