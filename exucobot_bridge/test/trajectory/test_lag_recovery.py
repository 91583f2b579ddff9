"""Lag recovery: after a stall, an underrun, a burst or a start in motion the playout returns
to its nominal delay within a bounded time, every command inside the joint-safe envelope.

All in robot time. The reference is a pendulum-like swing along x (33 mm, 0.7 Hz: 0.145 m/s,
0.64 m/s², the demo's size) plus a slow linear drift along y, so the y of the played reference
tells exactly which simulation time is played:
delay = newest arrived simulation time - (y - y0) / vy. Nominal: about (target - 0.5) samples.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from exucobot_bridge.trajectory.limit_guard import backward_euler_peaks, within_limits
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer import Streamer, StreamerConfig

from .conftest import CENTER_BASE_M

MS = 1_000_000
PERIOD_S = 0.005  # 200 Hz, the demo's sample rate
PERIOD_NS = 5 * MS
TARGET = 4  # config/haptic.yaml
ENVELOPE = dataclasses.replace(  # LoopConfig's joint-safe envelope around the Panda
    PANDA, translation_velocity_m_s=0.5, translation_acceleration_m_s2=1.5,
    translation_jerk_m_s3=750.0)  # fmt: skip
VY_M_S = 0.02


class Swing:
    """x: sinusoid at 0.7 Hz starting at phase `phase_rad` (33 mm); y: linear at VY_M_S."""

    def __init__(self, phase_rad: float = 1.0, amplitude_m: float = 0.033) -> None:
        self.phase, self.amplitude, self.omega = phase_rad, amplitude_m, 2 * math.pi * 0.7

    def sample(self, k: int) -> ReferenceSample:
        t = k * PERIOD_S
        a, w, ph = self.amplitude, self.omega, self.phase
        s, c = math.sin(w * t + ph), math.cos(w * t + ph)
        position = (CENTER_BASE_M[0] + a * (s - math.sin(ph)), CENTER_BASE_M[1] + VY_M_S * t,
                    CENTER_BASE_M[2])  # fmt: skip
        velocity = (a * w * c, VY_M_S, 0.0)
        acceleration = (-a * w * w * s, 0.0, 0.0)
        return ReferenceSample(k, t, PERIOD_S, 0, position, velocity, acceleration)


def regular(n: int, swing: Swing | None = None) -> list[tuple[int, ReferenceSample]]:
    """Samples 1..n-1, each arriving at its own time."""
    swing = swing or Swing()
    return [(k * PERIOD_NS, swing.sample(k)) for k in range(1, n)]


def every_ms(start_ms: int, stop_ms: int) -> list[int]:
    return [i * MS for i in range(start_ms, stop_ms)]


class Run(NamedTuple):
    streamer: Streamer
    t_s: np.ndarray  # robot time of each tick
    twists: np.ndarray  # (N, 6) commands
    delays_s: np.ndarray  # newest arrived sim time - played sim time
    errors_m: np.ndarray  # |commanded position - bare reference (without the blend)|
    fills: np.ndarray


def play(arrivals, ticks_ns: list[int], config: StreamerConfig | None = None) -> Run:
    """Drive a streamer at the robot times `ticks_ns`; a gap between two ticks is a stall of
    the loop (the samples that arrived meanwhile are offered at the next tick, as the ring
    delivers them)."""
    streamer = Streamer(config or StreamerConfig(target_fill=TARGET), ENVELOPE, CENTER_BASE_M)
    pending = sorted(arrivals, key=lambda a: a[0])
    k, newest_s = 0, 0.0
    twists, delays, errors, fills = [], [], [], []
    bare = [0.0] * 12
    for now in ticks_ns:
        while k < len(pending) and pending[k][0] <= now:
            streamer.offer(pending[k][1], now)
            newest_s = max(newest_s, pending[k][1].sim_time_s)
            k += 1
        out = streamer.tick(now)
        twists.append(out.twist_base.copy())
        streamer._segment.evaluate_into(streamer._segment_t_s, bare)  # reference, no blend
        delays.append(newest_s - (bare[1] - CENTER_BASE_M[1]) / VY_M_S)
        errors.append(math.dist(out.commanded_position_base_m, bare[0:3]))
        fills.append(streamer.stats.fill)
    return Run(streamer, np.array(ticks_ns) * 1e-9, np.array(twists), np.array(delays),
               np.array(errors), np.array(fills))  # fmt: skip


def recovery_s(run: Run, after_s: float, tol_s: float = PERIOD_S) -> float:
    """Time after `after_s` from which the delay stays within `tol_s` of the undisturbed one
    (the median over the second before the disturbance)."""
    t, d = run.t_s, run.delays_s
    nominal = np.median(d[(t > after_s - 1.0) & (t < after_s - 0.05)])
    off = np.flatnonzero((t >= after_s) & (np.abs(d - nominal) > tol_s))
    return float(t[off[-1]] - after_s) if len(off) else 0.0


def rejoin_s(run: Run, after_s: float, tol_m: float = 0.5e-3) -> float:
    """Time after `after_s` from which the commanded position stays within `tol_m` of the
    reference."""
    off = np.flatnonzero((run.t_s >= after_s) & (run.errors_m > tol_m))
    return float(run.t_s[off[-1]] - after_s) if len(off) else 0.0


def assert_inside_the_envelope(run: Run) -> None:
    assert within_limits(backward_euler_peaks(run.twists), ENVELOPE)
    assert run.streamer.stats.planner_failures == 0


def test_undisturbed_the_delay_is_the_target_fill_less_half_a_sample():
    run = play(regular(700), every_ms(0, 3000))
    steady = run.delays_s[run.t_s > 1.0]
    assert abs(np.mean(steady) - (TARGET - 0.5) * PERIOD_S) < 0.5 * PERIOD_S
    assert np.ptp(steady) <= PERIOD_S + 1e-6  # the sawtooth of one sample
    assert run.streamer.stats.clamps == 0 and run.streamer.stats.skipped == 0


def test_a_100_ms_stall_of_the_loop_keeps_the_delay_and_rejoins_the_reference_in_0_3_s():
    # robot time = elapsed time: the tick after the stall comes 101 ms after the one before
    run = play(regular(900), every_ms(0, 2000) + every_ms(2100, 4000))
    stats = run.streamer.stats
    assert recovery_s(run, 2.1) == 0.0  # the playout time never fell behind
    assert stats.underruns == 0 and stats.skipped == 0 and stats.dropped_overflow == 0
    assert run.errors_m[run.t_s == 2.1][0] > 1e-3  # the held command left the reference
    assert rejoin_s(run, 2.1) < 0.3  # the blend brought the robot back onto it
    assert_inside_the_envelope(run)


def test_a_100_ms_producer_stall_resumes_on_schedule_at_the_nominal_delay():
    # samples 400..419 (2.0-2.1 s) arrive together at 2.1 s: an underrun, then a burst
    arrivals = [(max(at, 2100 * MS) if 400 <= s.sequence < 420 else at, s)
                for at, s in regular(900)]  # fmt: skip
    run = play(arrivals, every_ms(0, 4000))
    stats = run.streamer.stats
    assert stats.underruns == 1 and stats.dropped_overflow == 0
    assert recovery_s(run, 2.1) < 0.02  # not the 80 ms the burst would add
    assert rejoin_s(run, 2.1) < 0.3
    assert_inside_the_envelope(run)


def test_a_burst_of_early_samples_is_skipped_back_to_the_nominal_delay_within_0_2_s():
    # from 2.0 s on the producer runs 60 ms ahead: 12 samples arrive at once, then on time
    arrivals = [(max(at - 60 * MS, 1995 * MS) if s.sequence >= 400 else at, s)
                for at, s in regular(900)]  # fmt: skip
    run = play(arrivals, every_ms(0, 4000))
    stats = run.streamer.stats
    assert run.fills.max() >= TARGET + 10  # the excess arrived
    assert recovery_s(run, 1.995) < 0.2  # skipped after one 150 ms window of excess
    assert np.all(run.fills[run.t_s > 2.2] <= TARGET)
    assert 10 <= stats.skipped <= 13 and stats.underruns == 0 and stats.dropped_overflow == 0
    assert rejoin_s(run, 1.995) < 0.5
    assert_inside_the_envelope(run)


def test_a_burst_beyond_the_capacity_is_skipped_not_replayed():
    # 150 ms ahead: 30 samples at once, twice the capacity (16); before, the buffer stayed
    # full and the gap handling replayed the dropped time
    arrivals = [(max(at - 150 * MS, 1995 * MS) if s.sequence >= 400 else at, s)
                for at, s in regular(900)]  # fmt: skip
    run = play(arrivals, every_ms(0, 4000))
    assert np.all(run.fills[run.t_s > 2.0] <= 16)  # the capacity holds from the next tick
    assert recovery_s(run, 1.995) < 0.2
    assert np.all(run.fills[run.t_s > 2.2] <= TARGET)
    assert run.streamer.stats.underruns == 0
    assert_inside_the_envelope(run)


def test_a_first_sample_already_moving_starts_on_schedule_without_filling_the_buffer():
    # 50 mm at 0.7 Hz: 0.22 m/s when the robot starts from rest (before: a ~290 ms Ruckig
    # catch-up, during which the buffer overflowed)
    run = play(regular(700, Swing(phase_rad=0.0, amplitude_m=0.05)), every_ms(0, 3000))
    stats = run.streamer.stats
    assert run.fills.max() <= TARGET and stats.dropped_overflow == 0 and stats.skipped == 0
    nominal = (TARGET - 0.5) * PERIOD_S
    playing = run.t_s >= 0.025
    assert np.all(np.abs(run.delays_s[playing] - nominal) <= PERIOD_S)  # from the start
    assert rejoin_s(run, 0.0) < 1.5  # at half the envelope, from rest onto 0.22 m/s (1.2 s)
    assert stats.clamps == 0
    assert_inside_the_envelope(run)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
# a loop stall while the fill's sawtooth was at its top closed the skip window on that one
# tick and skipped a sample more: the delay sat 0.9 period low, 5.2 ms off 1 s later
@example(loop_stalls=[(2300, 150)], producer_stall=(300, 132), phase=0.0)
@given(
    loop_stalls=st.lists(st.tuples(st.integers(300, 2500), st.integers(2, 150)), max_size=4),
    producer_stall=st.tuples(st.integers(300, 2500), st.integers(0, 200)),
    phase=st.floats(0.0, 6.28),
)
def test_random_stalls_and_bursts_stay_inside_the_envelope_and_end_at_the_nominal_delay(
    loop_stalls, producer_stall, phase
):
    ticks, skip_until = [], -1
    stalls = dict(loop_stalls)
    for i in range(4000):
        if i < skip_until:
            continue
        ticks.append(i * MS)
        if i in stalls:
            skip_until = i + stalls[i]
    start, length = producer_stall
    arrivals = [(max(at, (start + length) * MS) if start * MS <= at < (start + length) * MS
                 else at, s) for at, s in regular(900, Swing(phase))]  # fmt: skip
    run = play(arrivals, ticks)
    # (a flood beyond twice the capacity while not playing drops the oldest samples: counted
    # in dropped_overflow, never replayed)
    assert_inside_the_envelope(run)
    end = run.t_s > 3.5  # 1 s after the last disturbance
    assert np.all(np.abs(run.delays_s[end] - (TARGET - 0.5) * PERIOD_S) <= PERIOD_S)
