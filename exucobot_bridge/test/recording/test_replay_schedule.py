"""Replay timing: recorded send times, scaled, offset; bad settings named."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.recording.replay_schedule import ReplayConfig, plan_replay
from exucobot_bridge.recording.session_reader import RecordedMessage


def messages(times_ms: list[float]) -> list[RecordedMessage]:
    return [RecordedMessage("/w", "geometry_msgs/msg/WrenchStamped", int(t * 1e6) + 500_000,
                            int(t * 1e6), bytes([i])) for i, t in enumerate(times_ms)]


def test_recorded_send_times_are_kept_relative_to_the_first() -> None:
    plan = plan_replay(messages([1000.0, 1004.0, 1012.0]), ReplayConfig())
    np.testing.assert_allclose(plan.due_s, [0.0, 0.004, 0.012])
    assert plan.period_s == pytest.approx(0.012 + 0.006)  # plus the median step


def test_a_looped_replay_keeps_one_period_between_passes_on_its_own_clock() -> None:
    """Pass k is due k periods after the replay started, whenever the pass before it ended:
    each pass used to start over from when the last one had finished, so a late pass shifted
    every later one (a loaded machine: the second push came 30 ms late at rate 4)."""
    plan = plan_replay(messages([1000.0, 1004.0, 1012.0]), ReplayConfig(loop=True))
    assert [plan.send_time_s(0, i) for i in range(3)] == pytest.approx([0.0, 0.004, 0.012])
    assert [plan.send_time_s(3, i) for i in range(3)] == pytest.approx(
        [3 * 0.018, 3 * 0.018 + 0.004, 3 * 0.018 + 0.012])


def test_rate_scales_and_offset_skips() -> None:
    plan = plan_replay(messages([100.0, 110.0, 120.0, 130.0]),
                       ReplayConfig(rate=2.0, start_offset_s=0.015))
    np.testing.assert_allclose(plan.due_s, [0.0025, 0.0075])
    assert [m.data for m in plan.messages] == [bytes([2]), bytes([3])]


def test_out_of_order_recordings_are_replayed_in_send_order() -> None:
    plan = plan_replay(messages([5.0, 1.0, 3.0]), ReplayConfig())
    assert [m.data for m in plan.messages] == [bytes([1]), bytes([2]), bytes([0])]


@pytest.mark.parametrize(("config", "named"), [
    (dict(rate=0.0), "rate must be > 0"),
    (dict(rate=float("nan")), "rate must be > 0"),
    (dict(start_offset_s=-1.0), "start_offset_s must be >= 0"),
])
def test_bad_settings_are_named(config, named) -> None:
    with pytest.raises(ConfigError, match=named):
        ReplayConfig(**config)


def test_offset_past_the_end_and_empty_input_are_named() -> None:
    with pytest.raises(ConfigError, match="past the end of the recording"):
        plan_replay(messages([100.0, 110.0]), ReplayConfig(start_offset_s=1.0))
    with pytest.raises(ConfigError, match="nothing to replay"):
        plan_replay([], ReplayConfig())
