"""loop/tracking_episode_report.py: each finished over-limit episode becomes one rate-limited
log line naming how long and how far the command was off the reference; the loop's state
record carries the episode from the streamer to the node."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.loop.tracking_episode_report import EpisodeTotals, TrackingEpisodeReport
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig
from exucobot_bridge.trajectory.reference_sample import ReferenceSample


def test_a_finished_episode_is_one_line_with_how_long_and_how_far() -> None:
    report = TrackingEpisodeReport()
    assert report.take(EpisodeTotals(0, 0.0, 0.0, 0.0, 0.0), 0.0) is None  # none over yet
    assert report.take(EpisodeTotals(1, 0.352, 0.0354, 0.352, 0.0354), 0.1) == (
        "the reference asked for more than the robot's limits allow: the command left it for "
        "0.352 s, by up to 35.4 mm, and is back on it (1 in total, the farthest 35.4 mm)")
    assert report.take(EpisodeTotals(1, 0.352, 0.0354, 0.352, 0.0354), 2.0) is None  # the same


def test_episodes_within_the_interval_are_summed_into_the_next_line() -> None:
    report = TrackingEpisodeReport(min_interval_s=1.0)
    assert report.take(EpisodeTotals(1, 0.1, 0.01, 0.1, 0.01), 0.0) is not None
    assert report.take(EpisodeTotals(2, 0.4, 0.05, 0.3, 0.05), 0.4) is None
    line = report.take(EpisodeTotals(4, 0.6, 0.05, 0.1, 0.002), 1.2)
    assert line is not None
    assert "3 episodes since the last report, 0.500 s off it in all, the last 0.100 s" in line
    assert line.endswith("(4 in total, the farthest 50.0 mm)")


def test_a_negative_interval_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="tracking episode report interval"):
        TrackingEpisodeReport(min_interval_s=-1.0)


def test_the_loop_record_carries_an_over_limit_episode_to_the_report() -> None:
    """A ±15 mm sinusoid along x asking 3 m/s² (the joints allow about 2.2 along x around the
    ready pose, with the margin) for 1.5 s, then a step back to the start: one episode, from
    the first clamp until the command is back on the reference."""
    config = LoopConfig(backend="mock", realtime=False,
                        mock=MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0))
    channels = LoopChannels(memoryview(bytearray(L.regions().total)))
    loop = ControlLoop(config, MockPanda(config.mock), channels)
    p0 = loop.state.position_base_m.copy()
    omega = math.sqrt(3.0 / 0.015)
    report, lines = TrackingEpisodeReport(), []
    for tick in range(3000):
        if tick % 5 == 0:
            t = (tick + 5) * 1e-3
            s = 0.015 * math.sin(omega * t) if t < 1.5 else 0.0
            v = 0.015 * omega * math.cos(omega * t) if t < 1.5 else 0.0
            channels.ring.push(ReferenceSample.from_arrays(
                tick // 5, t, 0.005, 0, p0 + np.array([s, 0.0, 0.0]), np.array([v, 0.0, 0.0])))
        loop.tick()
        if tick % 100 == 0:  # the node's status rate
            rec = channels.state.record
            line = report.take(EpisodeTotals(
                int(rec.view(np.int64)[L.S_EPISODES]), float(rec[L.S_TIME_OFF_S]),
                float(rec[L.S_FARTHEST_M]), float(rec[L.S_EPISODE_S]),
                float(rec[L.S_EPISODE_MAX_M])), tick * 1e-3)
            if line is not None:
                lines.append(line)
    assert loop.state.error is None, channels.read_text()["last_error"]
    stats = loop.streamer.stats
    episode = stats.last_tracking_episode
    assert episode is not None and stats.finished_tracking_episodes == 1, stats
    assert channels.state.record.view(np.int64)[L.S_EPISODES] == 1
    # the swing out of reach, the way back on and the step at its end: one episode, which the
    # record carries and the report says once
    assert episode.max_offset_m > 0.005 and episode.duration_s > 1.0, episode
    assert len(lines) == 1, lines
    assert (f"the command left it for {episode.duration_s:.3f} s, by up to "
            f"{episode.max_offset_m * 1e3:.1f} mm, and is back on it") in lines[0]
