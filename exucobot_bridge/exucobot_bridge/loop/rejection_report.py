"""Node side of the streamer's rejected reference samples: a log line, not only a counter.

The loop counts rejected samples (NaN, an impossible jump, outside the workspace ...) in the
state record and keeps the last reason in the text slot; the node reads both at its status rate.
`RejectionReport.take` turns a rise of the count into one warning naming how many, the last
reason and the total, at most once per `min_interval_s` per reason (a stream of bad samples is
one line a second, not one per sample); rejections held back by the interval are counted into
the next line. Time comes in as seconds of any monotonic clock.
"""

from __future__ import annotations

from exucobot_bridge.errors import ConfigError


class RejectionReport:
    def __init__(self, min_interval_s: float = 1.0) -> None:
        if not min_interval_s >= 0.0:
            raise ConfigError(f"rejection report interval must be >= 0 s, got {min_interval_s}")
        self.min_interval_s = min_interval_s
        self._reported_total = 0
        self._last_line_s: dict[str, float] = {}

    def take(self, rejected_total: int, last_reason: str, now_s: float) -> str | None:
        """The warning to log now, or None (no new rejection, or the reason's interval runs)."""
        new = rejected_total - self._reported_total
        if new <= 0:
            return None
        reason = last_reason or "no reason given"
        last = self._last_line_s.get(reason)
        if last is not None and now_s - last < self.min_interval_s:
            return None
        self._last_line_s[reason] = now_s
        self._reported_total = rejected_total
        return (f"reference samples rejected: {new} since the last report, last because "
                f"{reason}; {rejected_total} in total")
