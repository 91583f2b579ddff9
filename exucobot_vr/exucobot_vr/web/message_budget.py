"""MessageBudget: how many messages a client may send (a token bucket; time passed in)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class MessageBudget:
    """``rate_per_s`` messages per second on average, bursts of up to ``burst`` messages."""

    rate_per_s: float
    burst: float
    _tokens: float = field(init=False)
    _last_ns: int | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self._tokens = self.burst

    def spend(self, now_ns: int) -> bool:
        """Count one message received at ``now_ns``; False when the client is over budget."""
        if self._last_ns is not None:
            elapsed_s = max(0, now_ns - self._last_ns) * 1e-9
            self._tokens = min(self.burst, self._tokens + elapsed_s * self.rate_per_s)
        self._last_ns = now_ns
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True
