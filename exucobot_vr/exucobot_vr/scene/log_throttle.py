"""When vr_sync repeats a log line: a throttle for errors that repeat with every state, and the
rule for deadline-missed warnings. Time is passed in (ns)."""

from __future__ import annotations

from dataclasses import dataclass

from exucobot_vr.errors import VrConfigError

DEADLINE_WARNINGS_FIRST = 3
"""The first this many deadline misses are each logged."""
DEADLINE_WARNINGS_EVERY = 100
"""After those, every this many-th miss is logged."""


@dataclass
class LogThrottle:
    """At most one line per ``period_ns``; the first line always passes."""

    period_ns: int
    _last_ns: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.period_ns, int) or self.period_ns < 0:
            raise VrConfigError(f"log throttle period_ns={self.period_ns!r} must be a whole "
                                "number of ns >= 0")

    def allow(self, now_ns: int) -> bool:
        """True if a line logged at ``now_ns`` passes (and then counts as the last one)."""
        if self._last_ns is not None and now_ns - self._last_ns < self.period_ns:
            return False
        self._last_ns = now_ns
        return True


def deadline_miss_is_logged(total_count: int, total_count_change: int) -> bool:
    """True if a deadline-missed event bringing the total to ``total_count`` (``change`` new
    misses) is logged: each of the first few, then every hundredth."""
    return ((total_count_change > 0 and total_count <= DEADLINE_WARNINGS_FIRST)
            or total_count % DEADLINE_WARNINGS_EVERY == 0)
