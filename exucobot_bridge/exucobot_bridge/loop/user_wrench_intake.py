"""Node side of `/franka/user_wrench`: which wrenches go to the loop, with which send time.

The loop applies each wrench `user_wrench_delay_s` after its send time (user_wrench_playout.py).
The send time is the header stamp when it lies within `clock_tolerance_ns` of the arrival on
this machine's wall clock; otherwise (no stamp, or another machine's clock) the wrench is timed by
its arrival, and the first such wrench gets a warning that says so. Wrenches with NaN/inf are
ignored. Only the mock, and a simulator backend with `franka.simulated_user_wrench`, take user
wrenches; a real robot feels the user's hand itself. Time comes in as wall-clock nanoseconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.loop_config import LoopConfig

CLOCK_TOLERANCE_NS = 1_000_000_000
"""A user wrench whose header stamp is further than this from its arrival is timed by arrival."""


@dataclass(frozen=True)
class UserWrenchDecision:
    """What to do with one arriving wrench. send_ns: its send time for the loop (wall clock, ns),
    None to ignore it; ignored: why it is ignored, for a throttled warning ("" = silently: the
    backend takes no user wrench); clock_warning: the one-time warning that wrenches are timed
    by arrival ("" = none now)."""

    send_ns: int | None
    ignored: str = ""
    clock_warning: str = ""


class UserWrenchArrivals:
    """How many user wrenches reached the node only after they were due (sent + delay_s), which
    the loop then applies at once, late — the node's report of whether a replayed push reached
    the robot with its recorded shape — and the transit times (send to this node's callback)
    as a histogram of TRANSIT_BIN_S bins, for their p50/p99."""

    TRANSIT_BIN_S = 1e-4
    TRANSIT_BINS = 10_000  # up to 1 s; longer transits count in the last bin

    def __init__(self, delay_s: float) -> None:
        if not (np.isfinite(delay_s) and delay_s >= 0.0):
            raise ConfigError(f"user wrench delay must be >= 0 s, got {delay_s!r}")
        self.delay_s = delay_s
        self._delay_ns = round(delay_s * 1e9)
        self.received = 0
        self.late = 0
        self.worst_late_s = 0.0
        self._transit_counts = np.zeros(self.TRANSIT_BINS, dtype=np.int64)

    def add(self, sent_wall_ns: int, received_wall_ns: int) -> None:
        self.received += 1
        transit_ns = received_wall_ns - sent_wall_ns
        self._transit_counts[min(max(transit_ns, 0) // round(self.TRANSIT_BIN_S * 1e9),
                                 self.TRANSIT_BINS - 1)] += 1
        late_ns = transit_ns - self._delay_ns
        if late_ns > 0:
            self.late += 1
            self.worst_late_s = max(self.worst_late_s, late_ns * 1e-9)

    def transit_quantile_s(self, q: float) -> float | None:
        """The q-quantile of the transit times (upper edge of its bin), None before any."""
        if not self.received:
            return None
        cumulative = np.cumsum(self._transit_counts)
        return float(np.searchsorted(cumulative, q * self.received) + 1) * self.TRANSIT_BIN_S

    def summary(self) -> str:
        transit = ""
        if self.received:
            p50, p99 = (self.transit_quantile_s(q) or 0.0 for q in (0.5, 0.99))
            transit = f"; transit p50 {p50 * 1e3:.1f} ms, p99 {p99 * 1e3:.1f} ms"
        return (f"user wrenches: {self.received} received, {self.late} after they were due "
                f"(sent + {self.delay_s * 1e3:.0f} ms; worst {self.worst_late_s * 1e3:.1f} ms "
                f"late){transit}")


def takes_user_wrench(config: LoopConfig) -> bool:
    """Whether the configured backend applies `/franka/user_wrench`: the mock always, fr3 and
    panda only with `franka.simulated_user_wrench` (a simulator that estimates no wrench)."""
    return config.backend == "mock" or config.franka.simulated_user_wrench


class UserWrenchIntake:
    """Finite check, stamp-or-arrival send time with its one-time warning, arrival statistics."""

    def __init__(self, delay_s: float, enabled: bool = True,
                 clock_tolerance_ns: int = CLOCK_TOLERANCE_NS) -> None:
        if clock_tolerance_ns < 0:
            raise ConfigError(f"user wrench clock tolerance must be >= 0 ns, got "
                              f"{clock_tolerance_ns}")
        self.enabled = enabled
        self.clock_tolerance_ns = clock_tolerance_ns
        self.arrivals = UserWrenchArrivals(delay_s)
        self._clock_warned = False

    @classmethod
    def from_config(cls, config: LoopConfig) -> UserWrenchIntake:
        return cls(config.user_wrench_delay_s, takes_user_wrench(config))

    def offer(self, wrench: np.ndarray, stamp_ns: int, received_ns: int) -> UserWrenchDecision:
        """Decide on a wrench (6,) [N, N·m] stamped `stamp_ns` (0: no stamp), arrived at
        `received_ns` (both this machine's wall clock, ns); an accepted one is counted."""
        if not self.enabled:
            return UserWrenchDecision(None)
        if not np.all(np.isfinite(wrench)):
            return UserWrenchDecision(None, ignored="user wrench with NaN/inf ignored")
        send_ns, warning = stamp_ns, ""
        if abs(received_ns - stamp_ns) > self.clock_tolerance_ns:
            if not self._clock_warned:
                self._clock_warned = True
                what = ("without a header stamp" if stamp_ns == 0 else
                        f"stamped {(stamp_ns - received_ns) * 1e-9:+.3f} s off this machine's "
                        "clock")
                warning = (f"user wrench {what}: applied by arrival time instead, so node "
                           "stalls reach the robot (stamp the messages when they are sent, on a "
                           "synced clock)")
            send_ns = received_ns
        self.arrivals.add(send_ns, received_ns)
        return UserWrenchDecision(send_ns, clock_warning=warning)
