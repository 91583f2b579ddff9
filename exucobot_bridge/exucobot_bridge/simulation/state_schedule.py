"""When mbs_sim sends the model's state (MbsState): due times on simulation time.

States go out on sample ticks. Due times advance by the state period, so the average rate is
`state_rate_hz` even when it does not divide the sample rate (60 of 200 Hz: intervals of 15, 15
and 20 ms); after a long tick the next state is due half a period later (not in a burst); a
simulation time far before the due time (a restarted model) is due at once.
"""

from __future__ import annotations

from exucobot_bridge.errors import ConfigError


class StateSchedule:
    """`due(sim_time_s)` on each sample tick: True when a state goes out at that tick."""

    def __init__(self, state_rate_hz: float) -> None:
        if not 0.0 < state_rate_hz <= 1000.0:
            raise ConfigError(f"state_rate_hz={state_rate_hz!r} must be in (0, 1000]")
        self.period_s = 1.0 / state_rate_hz
        self._next_s = 0.0

    def due(self, sim_time_s: float) -> bool:
        due_s = self._next_s
        if sim_time_s >= due_s - 1e-9 or sim_time_s < due_s - 2.0 * self.period_s:
            self._next_s = max(due_s + self.period_s, sim_time_s + 0.5 * self.period_s)
            return True
        return False
