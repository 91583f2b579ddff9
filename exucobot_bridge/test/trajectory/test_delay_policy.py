from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.trajectory.delay_policy import (
    HoldSegment,
    RuckigPlanner,
    drift_correction,
    stop_time_bound_s,
)
from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.streamer import Streamer, StreamerConfig

from .conftest import CENTER_BASE_M, Sinusoid, run_streamer

PERIOD = 1 / 30


def _stream(wave, ks, delay_ns=lambda k: 0):
    return [(round(k * PERIOD * 1e9) + delay_ns(k), wave.sample(k, PERIOD)) for k in ks]


@pytest.mark.parametrize("resume", ["full_duration", "catch_up"])
def test_an_underrun_holds_the_velocity_then_ramps_to_zero_within_the_bound(resume):
    wave = Sinusoid(0.1, 1.0)
    config = StreamerConfig(hold_timeout_s=0.1, resume_policy=resume)
    streamer = Streamer(config, PANDA, CENTER_BASE_M)
    run = run_streamer(streamer, _stream(wave, range(1, 40)), 2500)  # the stream just ends
    states = run["state"]
    hold = int(np.argmax(states == "HOLDING"))
    ramp = int(np.argmax(states == "RAMPING_DOWN"))
    rest = ramp + int(np.argmax(states[ramp:] == "WAITING_FOR_FILL"))
    held = run["twist"][hold + 5 : ramp]
    assert np.allclose(held, held[0])  # constant velocity while holding (thesis)
    assert (ramp - hold) * 1e-3 == pytest.approx(0.1, abs=0.0015)
    speed = float(np.max(np.abs(run["twist"][ramp - 1, :3])))
    planner = RuckigPlanner(PANDA, config.ruckig_fraction)
    bound = stop_time_bound_s(speed, planner.max_acceleration, planner.max_jerk)
    assert (rest - ramp) * 1e-3 <= bound + 0.002
    assert np.all(run["twist"][rest:] == 0.0)  # at rest, not coasting forever
    assert within_limits(backward_euler_peaks(run["twist"]), PANDA)
    assert streamer.stats.underruns == 1


def test_catch_up_resumes_a_late_stream_without_a_single_clamp():
    wave = Sinusoid(0.1, 1.0)
    late = lambda k: 400_000_000 if 30 <= k < 42 else 0  # noqa: E731 - 400 ms outage
    config = StreamerConfig(resume_policy="catch_up")
    streamer = Streamer(config, PANDA, (0.4, 0.0, 0.4))
    run = run_streamer(streamer, _stream(wave, range(1, 150), late), 5000)
    stats = streamer.stats
    assert stats.underruns >= 1 and stats.catch_ups >= 2  # start-up and resume
    assert stats.clamps == 0 and stats.planner_failures == 0
    assert within_limits(backward_euler_peaks(run["twist"]), PANDA)


def test_full_duration_resume_steps_the_velocity_and_the_guard_absorbs_it():
    wave = Sinusoid(0.1, 1.0)
    late = lambda k: 400_000_000 if 30 <= k < 42 else 0  # noqa: E731
    streamer = Streamer(StreamerConfig(resume_policy="full_duration"), PANDA, CENTER_BASE_M)
    run = run_streamer(streamer, _stream(wave, range(1, 150), late), 5000)
    assert streamer.stats.clamps > 0
    assert within_limits(backward_euler_peaks(run["twist"]), PANDA)


def test_ruckig_catch_up_takes_at_least_the_minimum_duration_and_reaches_the_target():
    planner = RuckigPlanner(PANDA)
    current = [0.4, 0.0, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    target = [0.42, 0.01, 0.4, 0.2, 0.1, 0.0, 1.0, 0.0, 0.0]
    plan = planner.catch_up(current, target, 0.05)
    assert plan is not None and plan.duration_s >= 0.05
    out = [0.0] * 12
    plan.evaluate_into(plan.duration_s, out)
    assert out[0:9] == pytest.approx(target, abs=1e-6)
    plan.evaluate_into(0.0, out)
    assert out[0:9] == pytest.approx(current, abs=1e-9)


def test_ruckig_jerk_agrees_with_the_finite_difference_of_its_acceleration():
    planner = RuckigPlanner(PANDA)
    plan = planner.ramp_to_zero([0.4, 0.0, 0.4, 0.8, -0.3, 0.1, 0.0, 0.0, 0.0])
    assert plan is not None
    t, h = 0.3 * plan.duration_s, 1e-4
    a, b, c = [0.0] * 12, [0.0] * 12, [0.0] * 12
    plan.evaluate_into(t - h, a)
    plan.evaluate_into(t, b)
    plan.evaluate_into(t + h, c)
    for i in range(3):
        assert b[9 + i] == pytest.approx((c[6 + i] - a[6 + i]) / (2 * h), abs=1.0)
        assert b[3 + i] == pytest.approx((c[i] - a[i]) / (2 * h), abs=1e-6)


def test_hold_segment_moves_at_constant_velocity():
    hold = HoldSegment((1.0, 2.0, 3.0), (0.1, 0.0, -0.2), math.inf)
    out = [0.0] * 12
    hold.evaluate_into(0.5, out)
    assert out[0:6] == pytest.approx([1.05, 2.0, 2.9, 0.1, 0.0, -0.2])
    assert out[6:12] == [0.0] * 6


def test_drift_correction_is_proportional_and_norm_bounded():
    assert drift_correction((0.001, 0, 0), (0, 0, 0), 2.0, 0.05) == pytest.approx((0.002, 0, 0))
    big = drift_correction((1.0, 1.0, 0), (0, 0, 0), 2.0, 0.05)
    assert math.hypot(*big) == pytest.approx(0.05)
