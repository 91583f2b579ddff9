from __future__ import annotations

import os
import random
from pathlib import Path

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.clock_skew import ArrivalJitter, SkewRegulator
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.streamer import Streamer, StreamerConfig

from .conftest import CENTER_BASE_M, Sinusoid

PERIOD = 1 / 30


def _simulate(
    skew: float, minutes: float, skew_bound: float, tick_s: float = 0.01, skip_window_s=0.1
):
    """Streamer fed by a simulation whose clock runs (1 + skew) times the robot's.

    The 1 kHz loop is simulated with a coarse `tick_s` (the regulator and buffer only see
    elapsed time and fill, so 10 ms ticks exercise the same code 10x faster). Arrival jitter is
    uniform in [0, 8] ms. Returns the fill after every tick and the final stats.
    """
    rng = random.Random(1)
    wave = Sinusoid(0.05, 0.2)
    config = StreamerConfig(
        tick_s=tick_s, skew_bound=skew_bound, capacity=16, skip_window_s=skip_window_s
    )
    streamer = Streamer(config, PANDA, CENTER_BASE_M)
    n_ticks = int(minutes * 60 / tick_s)
    tick_ns = round(tick_s * 1e9)
    fills = np.full(n_ticks, -1, dtype=np.int64)  # written now: resident before the RSS samples
    rss_kib = []  # resident set size every simulated minute
    minute_ticks = round(60.0 / tick_s)
    k = 1
    next_arrival_ns = round(PERIOD / (1 + skew) * 1e9)
    for i in range(n_ticks):
        now = i * tick_ns
        while next_arrival_ns <= now:
            streamer.offer(wave.sample(k, PERIOD), now)
            k += 1
            next_arrival_ns = round(k * PERIOD / (1 + skew) * 1e9 + rng.uniform(0, 8e6))
        streamer.tick(now)
        fills[i] = len(streamer._buffer)
        if i % minute_ticks == 0:
            rss_kib.append(_resident_kib())
    return fills, streamer.stats, rss_kib


def _resident_kib() -> int:
    """This process's resident set size now (not its peak), KiB."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") // 1024


@pytest.mark.parametrize("skew", [0.005, -0.005])
def test_a_half_percent_clock_skew_over_30_minutes_keeps_the_fill_bounded(skew):
    """30 simulated minutes at ±0.5 % skew: the playout rate's integral part learns the skew,
    so the fill settles on its set point (target − 0.5 with the current segment's rest: a mean
    of target − 1 buffered; the proportional part alone left it 0.3 samples off at 30 Hz),
    never drifts, never underruns, never skips; memory stays flat."""
    fills, stats, rss_kib = _simulate(skew, 30.0, skew_bound=0.02)
    steady = fills[1000:]  # after the first 10 s
    assert steady.min() >= 1 and steady.max() <= 4  # target 3: 2..3 buffered in steady state
    target = StreamerConfig().target_fill
    settled = fills[6000:]  # after the first minute
    quarters = settled[: len(settled) // 4], settled[-len(settled) // 4:]
    for part in quarters:
        assert abs(part.mean() - (target - 1)) < 0.05, part.mean()
    assert stats.underruns == 0 and stats.dropped_overflow == 0 and stats.skipped == 0
    assert stats.skew_factor == pytest.approx(1 + skew, abs=0.003)
    growth_kib = rss_kib[-1] - rss_kib[5]  # from minute 5 to minute 30
    print(f"skew {skew}: resident {rss_kib[5]} KiB at 5 min, {rss_kib[-1]} KiB at 30 min")
    assert growth_kib < 1024, f"memory grew {growth_kib} KiB over 25 simulated minutes"


def test_without_skew_regulation_nor_skipping_the_same_skew_fills_the_buffer_in_five_minutes():
    fills, stats, _ = _simulate(0.005, 5.0, skew_bound=0.0, skip_window_s=0.0)
    assert fills.max() == 16  # at capacity: each further sample skips the oldest, with a blend
    assert stats.skipped > 0 and stats.dropped_overflow == 0


def test_without_skew_regulation_skipping_ahead_keeps_the_fill_bounded_instead():
    fills, stats, _ = _simulate(0.005, 5.0, skew_bound=0.0)
    assert fills[1000:].max() <= 4 and stats.dropped_overflow == 0 and stats.underruns == 0
    # 0.5 % of 5 min at 30 Hz is 45 samples too many: each skipped once, never more
    assert 40 <= stats.skipped <= 50


def test_the_regulator_factor_stays_within_its_bound():
    regulator = SkewRegulator(skew_bound=0.02, gain_per_s=0.5)
    for fill in (0.0, 100.0):
        for _ in range(5000):
            factor = regulator.update(fill, 2.5, 0.033, 0.001)
        assert 0.98 <= factor <= 1.02
        assert factor == pytest.approx(0.98 if fill == 0.0 else 1.02)


def test_skew_bound_out_of_range_is_a_config_error():
    with pytest.raises(ConfigError, match=r"skew_bound must be in \[0, 0.5\)"):
        SkewRegulator(skew_bound=0.7)


def test_adaptive_target_fill_grows_with_arrival_jitter_within_its_bounds():
    jitter = ArrivalJitter(decay_time_s=30.0)
    t = 0
    for _ in range(100):
        t += round(PERIOD * 1e9)
        jitter.observe(t, PERIOD)
    assert jitter.target_fill(PERIOD, 2, 8) == 2  # regular arrivals: the lower bound
    jitter.observe(t + round(4 * PERIOD * 1e9), PERIOD)  # one 100 ms late arrival
    assert jitter.target_fill(PERIOD, 2, 8) == 4
    jitter.observe(t + round(40 * PERIOD * 1e9), PERIOD)
    assert jitter.target_fill(PERIOD, 2, 8) == 8  # capped


def test_the_streamer_adapts_its_target_fill_when_asked():
    wave = Sinusoid(0.05, 0.2)
    streamer = Streamer(StreamerConfig(adapt_target_fill=True), PANDA, CENTER_BASE_M)
    for k in range(1, 60):  # perfectly regular 30 Hz
        streamer.offer(wave.sample(k, PERIOD), round(k * PERIOD * 1e9))
    assert streamer.stats.target_fill == 2


def test_the_integral_waits_for_the_start_to_settle_then_learns_and_a_reset_keeps_it():
    regulator = SkewRegulator(skew_bound=0.02, gain_per_s=0.5, integral_gain_per_s2=0.25)
    assert regulator.settle_s == pytest.approx(4.0)  # 2 / gain
    regulator.reset(3.0, playout_start=True)
    for _ in range(3900):  # 3.9 s one sample above the set point: the start's transient
        regulator.update(3.5, 2.5, 0.005, 0.001)
    assert regulator.integral == 0.0
    for _ in range(1000):  # past the settling time: it integrates (0.25 · 5 ms · ~1 s)
        regulator.update(3.5, 2.5, 0.005, 0.001)
    learnt = regulator.integral
    assert learnt == pytest.approx(0.25 * 0.005 * 1.0, rel=0.15)
    regulator.reset(2.5)  # a skip or a resume: the clocks' skew is still the same
    assert regulator.integral == learnt and regulator.factor == 1.0 + learnt
    regulator.reset(2.5, playout_start=True)
    regulator.update(3.5, 2.5, 0.005, 0.001)
    assert regulator.integral == learnt  # settling again


def test_the_integral_is_held_within_the_bound():
    regulator = SkewRegulator(skew_bound=0.02, gain_per_s=0.5, integral_gain_per_s2=10.0,
                              settle_s=0.0)
    for _ in range(20000):
        regulator.update(100.0, 2.5, 0.033, 0.001)
    assert regulator.integral == 0.02 and regulator.factor == 1.02


def test_an_integral_gain_outside_0_10_is_refused_by_name():
    with pytest.raises(ConfigError, match="skew integral gain"):
        SkewRegulator(integral_gain_per_s2=-1.0)
    with pytest.raises(ConfigError, match="skew_integral_gain_per_s2"):
        StreamerConfig(skew_integral_gain_per_s2=11.0)
