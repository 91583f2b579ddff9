from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer import (
    Streamer,
    StreamerConfig,
    TickOutput,
)

from .conftest import CENTER_BASE_M, Sinusoid, run_streamer

MS = 1_000_000


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("target_fill", 0, r"target_fill = 0 is invalid; valid: integer in \[1, capacity=16\]"),
        ("resume_policy", "rewind", r"resume_policy = 'rewind'.*'full_duration' or 'catch_up'"),
        ("drift_policy", "gps", r"drift_policy = 'gps'.*'reference' or 'measured'"),
        ("interpolation", "linear", r"interpolation = 'linear'.*'quintic' or 'cubic'"),
        ("skew_bound", 0.5, r"skew_bound = 0.5 is invalid; valid: \[0, 0.1\]"),
        ("hold_timeout_s", -1.0, r"hold_timeout_s = -1.0"),
        ("workspace_radius_m", 0.0, r"workspace_radius_m = 0.0"),
        ("admission_factor", 0.5, r"admission_factor = 0.5 is invalid; valid: \[1, 100\]"),
    ],
)
def test_an_invalid_config_value_names_the_field_and_the_valid_range(field, value, message):
    with pytest.raises(ConfigError, match=message):
        StreamerConfig(**{field: value})


def _lag_error(resume: str, drift: str, wave: Sinusoid,
               over_limit: str = StreamerConfig.over_limit_policy
               ) -> tuple[np.ndarray, Streamer, dict]:
    """|commanded - reference 3 periods earlier| per tick over 4 s of a 30 Hz stream."""
    period = 1 / 30
    config = StreamerConfig(resume_policy=resume, drift_policy=drift,
                            over_limit_policy=over_limit)
    streamer = Streamer(config, PANDA, CENTER_BASE_M)
    arrivals = [(round(k * period * 1e9), wave.sample(k, period)) for k in range(1, 125)]
    run = run_streamer(streamer, arrivals, 4000)
    delayed = np.array([wave.state(i * 1e-3 - 3 * period)[0:3] for i in range(4000)])
    return np.linalg.norm(run["commanded"] - delayed, axis=1), streamer, run


def test_playout_waits_for_the_target_fill_then_follows_the_reference_three_periods_late():
    error, streamer, run = _lag_error("catch_up", "reference", Sinusoid(0.05, 0.5))
    first_playing = int(np.argmax(run["state"] == "PLAYING"))
    assert first_playing == 100  # the third sample arrives at 100 ms (thesis: 3 x 33 ms)
    assert set(run["state"][:first_playing]) == {"WAITING_FOR_FILL"}
    assert np.max(error[600:3900]) < 0.002
    assert within_limits(backward_euler_peaks(run["twist"]), PANDA)
    assert streamer.stats.clamps == 0


def test_a_start_in_motion_blends_onto_the_moving_reference_while_full_duration_drifts():
    wave = Sinusoid(0.1, 1.0)  # already at 0.63 m/s when the robot starts from rest
    catch_up, s1, _ = _lag_error("catch_up", "reference", wave)
    full, s2, _ = _lag_error("full_duration", "reference", wave, over_limit="clamp")
    corrected, _, _ = _lag_error("full_duration", "measured", wave, over_limit="clamp")
    rejoined, s3, _ = _lag_error("full_duration", "reference", wave)
    assert s1.stats.clamps == 0 and s1.stats.catch_ups == 1
    assert catch_up[200] > 0.02  # from rest, the robot first falls behind the moving reference
    # the blend (0.4 s at half the limits) ends on the reference, played on schedule: no time
    # to give back (before: a Ruckig catch-up to the first sample, then the skew regulation)
    assert np.max(catch_up[500:3900]) < 0.003
    assert s2.stats.clamps > 0  # the velocity step of principle 2 is absorbed by the guard
    assert np.min(full[1000:3900]) > 0.01  # and leaves a drift that stays (thesis)
    assert np.max(corrected[2500:3900]) < 0.002  # the bounded correction removes it
    # over_limit_policy 'pursue' (the default): once the guard stops clamping, a blend from
    # the command takes the drift out, within the limits
    assert s3.stats.tracking_episodes >= 1 and s3.stats.last_tracking_episode is not None
    assert np.max(rejoined[2500:3900]) < 0.002


def test_tick_returns_the_same_output_object_and_copy_detaches_it(sinusoid):
    streamer = Streamer(StreamerConfig(), PANDA, CENTER_BASE_M)
    first = streamer.tick(0)
    kept = first.copy()
    second = streamer.tick(MS)
    assert second is first and isinstance(kept, TickOutput)
    assert kept.twist_base is not first.twist_base


def test_bad_samples_never_raise_and_are_counted_with_their_reason(sinusoid):
    period = 1 / 30
    streamer = Streamer(StreamerConfig(), PANDA, CENTER_BASE_M)
    good = [(round(k * period * 1e9), sinusoid.sample(k, period)) for k in range(1, 30)]
    bad = [
        (5 * MS, ReferenceSample(100, 0.0, 0.03, 0, (math.nan, 0.0, 0.4))),
        (6 * MS, ReferenceSample(101, 0.0, -1.0, 0, CENTER_BASE_M)),
        (7 * MS, ReferenceSample(102, 0.0, 0.03, 0, (5.0, 0.0, 0.4))),
    ]
    run = run_streamer(streamer, good + bad, 900)
    stats = streamer.stats
    assert stats.rejected == 3
    assert stats.rejected_by_reason == {
        "NON_FINITE": 1,
        "DURATION_NOT_POSITIVE": 1,
        "OUTSIDE_WORKSPACE": 1,
    }
    assert stats.last_reject_reason == "sequence 102: position outside the workspace"
    assert "PLAYING" in set(run["state"])


def test_request_stop_ramps_to_zero_within_limits_and_stays_stopped(sinusoid):
    period = 1 / 30
    streamer = Streamer(StreamerConfig(), PANDA, CENTER_BASE_M)
    arrivals = [(round(k * period * 1e9), sinusoid.sample(k, period)) for k in range(1, 100)]
    run = run_streamer(
        streamer,
        arrivals,
        1500,
        on_tick=lambda i, now, s: s.request_stop(now) if i == 500 else None,
    )
    assert run["state"][499] == "PLAYING"
    speed = np.linalg.norm(run["twist"][499, :3])
    assert speed > 0.1
    stopped = int(np.argmax(run["state"] == "STOPPED"))
    # per-axis Ruckig limits at 0.9/√3 of the norm limits: v/A + 2A/J bounds the stop time
    a, j = 0.9 * 13.0 / math.sqrt(3), 0.9 * 6500.0 / math.sqrt(3)
    assert (stopped - 500) * 1e-3 <= speed / a + 2 * a / j + 0.002
    assert np.all(run["twist"][stopped:] == 0.0)
    assert within_limits(backward_euler_peaks(run["twist"]), PANDA)
    assert streamer.stats.ignored_after_stop > 0


arrival_noise = st.lists(
    st.tuples(
        st.integers(0, 120),  # delay in ms (gaps and bursts)
        st.sampled_from(["normal", "normal", "normal", "duplicate", "drop"]),
    ),
    min_size=45,
    max_size=45,
)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    noise=arrival_noise,
    resume=st.sampled_from(["full_duration", "catch_up"]),
    interpolation=st.sampled_from(["quintic", "cubic"]),
    robot=st.sampled_from([PANDA, FR3]),
    rate_hz=st.sampled_from([30.0, 100.0, 300.0]),
)
def test_random_arrival_patterns_never_produce_a_command_outside_the_limits(
    noise, resume, interpolation, robot, rate_hz
):
    # 0.1 m at 1.5 Hz: up to 0.94 m/s and 8.9 m/s², a demanding but admissible reference
    wave = Sinusoid(amplitude_m=0.1, frequency_hz=1.5, direction=(0.6, 0.0, 0.8))
    period = 1.0 / rate_hz
    arrivals = []
    for k, (delay_ms, kind) in enumerate(noise, start=1):
        if kind == "drop":
            continue
        at = round(k * period * 1e9) + delay_ms * MS  # delays reorder samples too
        arrivals.append((at, wave.sample(k, period)))
        if kind == "duplicate":
            arrivals.append((at + 3 * MS, wave.sample(k, period)))
    config = StreamerConfig(resume_policy=resume, interpolation=interpolation)
    streamer = Streamer(config, robot, CENTER_BASE_M)
    run = run_streamer(streamer, arrivals, int(45 * period * 1000) + 400)
    assert within_limits(backward_euler_peaks(run["twist"]), robot)
    assert np.all(np.isfinite(run["twist"]))


def _late_loop_run(drift: str, misses: bool) -> tuple[float, float]:
    """A Panda whose velocity follows 90 % of the command with a 50 ms lag (franky-sim's
    velocity controller loses 1.7-14 % of the travel); with `misses`, the loop reaches it only
    every 1-10 ms (seeded; the robot holds the command meanwhile — the loop at niceness 0 on a
    loaded machine: 1622 of 1770 sampled ticks came late, by up to 10 ms). The reference: a
    ±30 mm, 1.2 Hz swing at 200 Hz, samples on time. Returns the peak command speed (m/s)
    and, over the last 3 s, the largest distance along x between the robot and the swing
    delayed by the delay that fits best (m): how far the robot left the simulation's path."""
    wave = Sinusoid(0.03, 1.2)
    period = 0.005
    config = StreamerConfig(target_fill=4, capacity=64, drift_policy=drift)
    streamer = Streamer(config, PANDA, CENTER_BASE_M)
    rng = np.random.default_rng(7)
    robot = np.array(CENTER_BASE_M, dtype=float)
    now_ns, k, cmd, velocity = 0, 1, np.zeros(3), np.zeros(3)
    peak_speed, late = 0.0, []
    while now_ns < 6e9:
        steps = int(rng.integers(1, 11)) if misses else 1
        for _ in range(steps):  # the robot's 1 ms steps with the held command
            velocity += (0.9 * cmd - velocity) * (1e-3 / 0.05)
            robot += velocity * 1e-3
        now_ns += steps * MS
        while k * period * 1e9 <= now_ns:
            streamer.offer(wave.sample(k, period), round(k * period * 1e9))
            k += 1
        out = streamer.tick(now_ns, robot.copy())
        cmd = out.twist_base[0:3].copy()
        peak_speed = max(peak_speed, float(np.linalg.norm(cmd)))
        if now_ns > 3e9:
            late.append((now_ns * 1e-9, robot[0]))
    t, x = np.array(late).T
    off_path = min(float(np.abs(x - [wave.state(ti - d)[0] for ti in t]).max())
                   for d in np.arange(0.0, 0.1, 0.0025))
    return peak_speed, off_path


@pytest.mark.parametrize("drift", ["reference", "measured"])
@pytest.mark.parametrize("misses", [False, True])
def test_a_loop_late_at_most_ticks_keeps_the_robot_on_the_simulations_path(drift, misses):
    """Either drift policy, a robot that lags and loses travel, a loop late at most ticks (a
    non-real-time kernel): the robot stays within 6 mm of the (delayed) swing and the command
    below twice the swing's peak speed (measured: 4.4 / 3.0 mm, 0.38 / 0.27 m/s with late ticks;
    4.7 / 2.3 mm, 0.32 / 0.34 m/s without). Before the fix every late tick re-planned the
    blend, which so never played out: 395 mm off and 0.67 m/s with 'reference', 662 mm and
    1.6 m/s with 'measured' (there the blend's position offset was also reset to zero and the
    drift correction counted as a wish). On a loaded machine with the loop at niceness 0 this
    made franky-sim swing far around a small reference (CHANGELOG)."""
    peak_speed, off_path = _late_loop_run(drift, misses)
    swing_peak_m_s = 2 * math.pi * 1.2 * 0.03
    assert peak_speed < 2.0 * swing_peak_m_s, peak_speed
    assert off_path < 0.006, off_path


@pytest.mark.parametrize("budget_m_s2", [0.5, 4.0])
def test_a_stop_brakes_with_the_budget_it_is_given_below_and_above_the_profile(
        sinusoid, budget_m_s2):
    """A stop budget below the profile's 0.9 · 1.5 m/s² is kept (braking harder would move a
    joint beyond its limit there); one above is let through the guard for the ramp. The stop
    then takes v/budget (plus the jerk phases) and its acceleration never exceeds the budget,
    nor, below it, the profile."""
    period = 1 / 30
    envelope = replace(PANDA, translation_velocity_m_s=0.5, translation_acceleration_m_s2=1.5,
                       translation_jerk_m_s3=750.0)
    asked: list[tuple[float, ...]] = []

    def budget(velocity, shares) -> float:
        asked.append(tuple(velocity))
        return budget_m_s2

    streamer = Streamer(StreamerConfig(), envelope, CENTER_BASE_M, stop_acceleration=budget)
    wave = Sinusoid(0.05, 0.5)
    arrivals = [(round(k * period * 1e9), wave.sample(k, period)) for k in range(1, 100)]
    run = run_streamer(streamer, arrivals, 2500,
                       on_tick=lambda i, now, s: s.request_stop(now) if i == 1100 else None)
    speed = float(np.linalg.norm(run["twist"][1099, :3]))
    assert speed > 0.1 and len(asked) == 1
    assert streamer.stats.last_stop_acceleration_m_s2 == budget_m_s2
    stopped = int(np.argmax(run["state"] == "STOPPED"))
    acceleration = np.linalg.norm(np.diff(run["twist"][1099:stopped + 1, :3], axis=0),
                                  axis=1) / 1e-3
    j = 0.9 * 750.0
    assert acceleration.max() <= budget_m_s2 * (1 + 1e-6)
    assert (stopped - 1100) * 1e-3 <= speed / budget_m_s2 + 2 * budget_m_s2 / j + 0.003
    assert (stopped - 1100) * 1e-3 >= speed / budget_m_s2 * 0.95
