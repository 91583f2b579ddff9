"""When to republish each recorded message: the recorded timing, scaled, offset, looped."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.recording.session_reader import RecordedMessage


@dataclass(frozen=True)
class ReplayConfig:
    """rate: playback speed factor (2.0 = twice as fast); start_offset_s: skip this much of the
    recording (its time, from its first message); loop: start over after the last message."""

    rate: float = 1.0
    start_offset_s: float = 0.0
    loop: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rate) and self.rate > 0.0):
            raise ConfigError(f"rate must be > 0, got {self.rate}")
        if not (np.isfinite(self.start_offset_s) and self.start_offset_s >= 0.0):
            raise ConfigError(f"start_offset_s must be >= 0, got {self.start_offset_s}")


@dataclass(frozen=True)
class ReplaySchedule:
    due_s: np.ndarray
    """(n,) send time of each message after the replay starts, s (one pass)"""
    messages: tuple[RecordedMessage, ...]
    period_s: float
    """one pass including the gap before it starts over, s"""

    def send_time_s(self, pass_index: int, message_index: int) -> float:
        """When message `message_index` of pass `pass_index` (0 = the first) is due, s after
        the replay started: passes follow each other every `period_s` on the replay's own
        clock, so a pass that ran late does not delay the ones after it."""
        return pass_index * self.period_s + float(self.due_s[message_index])


def recorded_time_ns(m: RecordedMessage) -> int:
    """The publisher's send time if the recording has it, else the recorder's receipt time."""
    return m.publish_time_ns or m.log_time_ns


def plan_replay(messages: Sequence[RecordedMessage], config: ReplayConfig) -> ReplaySchedule:
    if not messages:
        raise ConfigError("nothing to replay: no messages")
    times = np.array([recorded_time_ns(m) for m in messages], dtype=np.int64)
    order = np.argsort(times, kind="stable")
    times = times[order]
    ordered = [messages[i] for i in order]
    start = times[0] + int(config.start_offset_s * 1e9)
    keep = times >= start
    if not keep.any():
        span = (times[-1] - times[0]) * 1e-9
        raise ConfigError(f"start_offset_s {config.start_offset_s} s is past the end of the "
                          f"recording ({span:.3f} s long)")
    times = times[keep]
    kept = tuple(m for m, k in zip(ordered, keep, strict=True) if k)
    due = (times - start) * 1e-9 / config.rate
    step = float(np.median(np.diff(due))) if len(due) > 1 else 0.0
    return ReplaySchedule(due, kept, float(due[-1] + step))
