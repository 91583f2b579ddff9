"""The robot's lag identified online (trajectory/lag_identification.py) and led by
(StreamerConfig.lag_compensation), in simulated time with the real loop and mock Panda, whose
velocity follows the command through a first-order lag (MockPandaConfig.velocity_lag_s)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from exucobot_bridge.analysis.tracking import crossing_delays_s
from exucobot_bridge.harness.scenario import Scenario
from exucobot_bridge.harness.system_sim import SystemRun, run
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.lag_identification import LagEstimator
from exucobot_bridge.trajectory.limit_profiles import PANDA
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer import Streamer
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

CENTER_BASE_M = (0.45, 0.0, 0.4)


def delays_ms(r: SystemRun, series: str, after_s: float = 0.0) -> np.ndarray:
    """Crossing delays of `series` (x) behind the sent UIP at 11 levels of its swing, from
    `after_s` on, ms (the measure of test/harness/test_system_sim.py's delay test)."""
    x0 = r.sample_position_base_m[0, 0]
    sent = r.sample_position_base_m[:, 0] - x0
    levels = np.linspace(-0.5, 0.5, 11) * np.abs(sent).max()
    on_sent, on = r.sample_sent_s >= after_s, r.t_s >= after_s
    return 1e3 * crossing_delays_s(r.sample_sent_s[on_sent], sent[on_sent], r.t_s[on],
                                   getattr(r, series)[on, 0] - x0, levels)


def play_multisine(lag_s: float, ticks: int, amplitude_m: float = 1.0):
    """A 3-axis multi-sine (3, 2, 1 cm at 0.5, 0.65, 0.35 Hz) at 200 Hz through the loop."""
    config = LoopConfig(backend="mock", realtime=False,
                        streamer=StreamerConfig(lag_compensation=True),
                        mock=MockPandaConfig(velocity_lag_s=lag_s))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    amplitudes = np.array([0.03, 0.02, 0.01]) * amplitude_m
    omegas = 2 * math.pi * np.array([0.5, 0.65, 0.35])
    for tick in range(ticks):
        if tick % 5 == 0:
            t = (tick + 5) * 1e-3
            p = p0 + amplitudes * np.sin(omegas * t)
            v = amplitudes * omegas * np.cos(omegas * t)
            a = -amplitudes * omegas**2 * np.sin(omegas * t)
            channels.ring.push(ReferenceSample.from_arrays(tick // 5 + 1, t, 0.005, 0, p, v, a))
        loop.tick()
    return loop.streamer.stats


@pytest.mark.parametrize("lag_s", [0.015, 0.03])
def test_the_identified_lag_is_the_mocks_within_10_percent(lag_s: float):
    stats = play_multisine(lag_s, 4000)
    assert stats.lag_identified
    assert stats.identified_lag_s == pytest.approx(lag_s, rel=0.10)


def test_without_motion_the_identification_says_so_and_the_default_stands():
    stats = play_multisine(0.03, 3000, amplitude_m=0.0)
    assert not stats.lag_identified
    assert stats.identified_lag_s == StreamerConfig().default_lag_s


def test_an_estimator_fed_a_known_lag_fits_it_and_refuses_an_implausible_one():
    estimator = LagEstimator(default_lag_s=0.02)
    for k in range(5000):  # p_cmd − p_meas = 12 ms × v, plus a static 1 mm offset
        v = 0.1 * math.sin(k * 1e-3 * 3.0)
        estimator.update([0.012 * v + 1e-3, 0.0, 0.0], [v, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert estimator.converged and estimator.lag_s == pytest.approx(0.012, rel=1e-3)
    backwards = LagEstimator(default_lag_s=0.02)
    for k in range(5000):  # the robot ahead of its command: no lag to lead by
        v = 0.1 * math.sin(k * 1e-3 * 3.0)
        backwards.update([-0.012 * v, 0.0, 0.0], [v, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert not backwards.identified and backwards.lag_s == 0.02
    for _ in range(20000):  # at rest after: not converged any more, the fit stands
        estimator.update([1e-3, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert not estimator.converged and estimator.lag_s == pytest.approx(0.012, rel=1e-3)


def test_leading_by_the_lag_takes_the_lead_off_the_pendulums_delay():
    """The pushed pendulum at 200 Hz, fill 3: the lead grows smoothly (before the push) to
    what the fill keeps buffered beyond the segment being played, (3 − 1) × 5 ms = 10 ms (the
    default 15 ms and the identified 14.5 ms are longer); the reference plays 10 ms earlier
    and the end effector follows 10 ms sooner (±1.5 ms, judged from 3 s on), with no clamp,
    no underrun."""
    base = Scenario(duration_s=6.0)
    plain = run(replace(base, loop=replace(base.loop, streamer=replace(
        base.loop.streamer, lag_compensation=False))))
    streamer = replace(base.loop.streamer, lag_compensation=True)
    led = run(replace(base, loop=replace(base.loop, streamer=streamer)))
    lead_ms = (StreamerConfig().target_fill - 1) * 5.0
    assert led.streamer_stats is not None and led.streamer_stats.lag_identified
    assert led.streamer_stats.lead_s * 1e3 == pytest.approx(lead_ms, abs=0.05)
    for series in ("reference_base_m", "measured_base_m"):
        gained = float(np.median(delays_ms(plain, series, after_s=3.0))
                       - np.median(delays_ms(led, series, after_s=3.0)))
        assert gained == pytest.approx(lead_ms, abs=1.5), (series, gained)
    assert led.counters["clamps"] == 0 and led.fault == "" and led.counters["underruns"] == 0


def _late_samples_run(compensate: bool) -> tuple[float, int]:
    """A ±30 mm, 1.2 Hz swing at 200 Hz, every tenth sample 40 ms late (it overtakes
    nothing: the buffer plays the others around the gap until it comes), to a robot whose
    velocity follows the command through a 15 ms first-order lag. Returns the largest
    distance along x between the robot and the swing delayed by the delay that fits best
    over the last 3 s (m), and the guard's clamps."""
    period, lag_s = 0.005, 0.015
    config = StreamerConfig(lag_compensation=compensate)
    streamer = Streamer(config, PANDA, CENTER_BASE_M)
    robot = np.array(CENTER_BASE_M, dtype=float)
    velocity, cmd = np.zeros(3), np.zeros(3)
    due: list[tuple[int, ReferenceSample]] = []
    for k in range(1, 1400):
        t = k * period
        p = np.array(CENTER_BASE_M) + np.array([0.03 * math.sin(2 * math.pi * 1.2 * t), 0, 0])
        w = 2 * math.pi * 1.2
        v = np.array([0.03 * w * math.cos(w * t), 0.0, 0.0])
        a = np.array([-0.03 * w * w * math.sin(w * t), 0.0, 0.0])
        late_ns = 40_000_000 if k % 10 == 0 else 0
        due.append((round(t * 1e9) + late_ns, ReferenceSample.from_arrays(k, t, period, 0, p,
                                                                          v, a)))
    due.sort(key=lambda d: d[0])
    i, trace = 0, []
    for tick in range(7000):
        now_ns = tick * 1_000_000
        while i < len(due) and due[i][0] <= now_ns:
            streamer.offer(due[i][1], now_ns)
            i += 1
        velocity += (cmd - velocity) * (1e-3 / lag_s)
        robot += velocity * 1e-3
        cmd = streamer.tick(now_ns, robot.copy()).twist_base[0:3].copy()
        if now_ns > 3e9:
            trace.append((now_ns * 1e-9, robot[0] - CENTER_BASE_M[0]))
    t_s, x = np.array(trace).T
    w = 2 * math.pi * 1.2
    off = min(float(np.abs(x - 0.03 * np.sin(w * (t_s - d))).max())
              for d in np.arange(0.0, 0.06, 0.0005))
    return off, streamer.stats.clamps


def test_leading_over_late_samples_spans_the_missing_one_as_the_playout_will():
    """Looking ahead past a sample still missing, the lead spans it by simulation time (a
    segment of the missing sample's duration to the one after it swung the reference 160 mm
    off a 7 cm circle on franky-sim, 2407 clamps; here 0.48 mm off, 358 clamps): with every
    tenth sample 40 ms late the robot stays on the swing as closely as without the lead
    (within 0.05 mm; measured 0.21 against 0.20 mm). When the late sample comes, the path
    ahead through it replaces the one across its gap: at most one clamp per late sample
    (measured 43 for 139)."""
    plain_off, plain_clamps = _late_samples_run(False)
    led_off, led_clamps = _late_samples_run(True)
    assert plain_clamps == 0 and led_clamps <= 1399 // 10, (plain_clamps, led_clamps)
    assert led_off <= plain_off + 5e-5, (led_off, plain_off)
