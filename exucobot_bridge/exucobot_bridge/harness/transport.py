"""Seeded transport models for the links of the system, in simulated time (integer ns).

A :class:`Link` stands for one DDS topic between two nodes: what is sent at ``sent_ns`` is
delivered at ``sent_ns + delay`` unless it is lost. The delay is drawn per message from the
link's distribution (none, or a log-normal with the given mean and standard deviation, clipped
to ``[delay_min_s, delay_max_s]``); loss is independent (``loss_probability``) or in bursts
(``burst_probability`` starts a burst of ``burst_length`` lost messages); stall windows hold
every message that would arrive inside them until the window ends (a receiver's executor
that stopped, then delivers a bunch). Best-effort links reorder when delays cross; an
``in_order`` link (reliable DDS) never delivers a message before an earlier one.

Everything random comes from one ``numpy.random.Generator`` per link, seeded by the scenario:
same seed, same deliveries, bit for bit.

The thesis's measured network (§5, Fig. 5.6: mean 10 ms, σ 8 ms, max 71 ms) is
:data:`THESIS_NETWORK`.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Generic, TypeVar

import numpy as np

from exucobot_bridge.errors import ConfigError

T = TypeVar("T")


@dataclass(frozen=True)
class StallWindow:
    """Messages due inside [start_s, start_s + duration_s) arrive at its end (simulated s)."""

    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        for name in ("start_s", "duration_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"stall {name}={value!r} must be a finite number >= 0 (s)")


@dataclass(frozen=True)
class LinkConfig:
    """One link's transport. Delays in s, probabilities in [0, 1] (ConfigError names the field).

    delay_mean_s, delay_sigma_s: the delay's mean and standard deviation; sigma 0 = a fixed
    delay. delay_min_s, delay_max_s: the clip range (max 0 = no upper clip). loss_probability:
    each message lost independently. burst_probability, burst_length: a message starts a burst
    of `burst_length` lost messages (itself included) with this probability. stalls: windows
    that hold deliveries. in_order: deliver in send order (reliable DDS), else by arrival.
    """

    delay_mean_s: float = 0.0
    delay_sigma_s: float = 0.0
    delay_min_s: float = 0.0
    delay_max_s: float = 0.0
    loss_probability: float = 0.0
    burst_probability: float = 0.0
    burst_length: int = 0
    stalls: tuple[StallWindow, ...] = field(default_factory=tuple)
    in_order: bool = False

    def __post_init__(self) -> None:
        for name in ("delay_mean_s", "delay_sigma_s", "delay_min_s", "delay_max_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"link {name}={value!r} must be a finite delay >= 0 s")
        if self.delay_max_s and self.delay_max_s < max(self.delay_min_s, 0.0):
            raise ConfigError(f"link delay_max_s={self.delay_max_s!r} must be >= delay_min_s="
                              f"{self.delay_min_s!r} (or 0 for no upper clip)")
        for name in ("loss_probability", "burst_probability"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
                raise ConfigError(f"link {name}={value!r} must be a probability in [0, 1]")
        if (not isinstance(self.burst_length, int) or isinstance(self.burst_length, bool)
                or self.burst_length < 0):
            raise ConfigError(f"link burst_length={self.burst_length!r} must be a whole number "
                              ">= 0 of messages")
        if self.burst_probability > 0.0 and self.burst_length == 0:
            raise ConfigError("link burst_probability > 0 needs burst_length >= 1")


IDEAL = LinkConfig()
"""No delay, no loss."""

THESIS_NETWORK = LinkConfig(delay_mean_s=0.010, delay_sigma_s=0.008, delay_max_s=0.071)
"""The thesis's measured round of the network between its two PCs: mean 10 ms, σ 8 ms,
max 71 ms (log-normal, clipped)."""


@dataclass
class LinkStats:
    """Counts of one link: sent, lost (loss or burst), delivered; the largest delay, ns."""

    sent: int = 0
    lost: int = 0
    delivered: int = 0
    delay_max_ns: int = 0


class Link(Generic[T]):
    """A seeded one-way link. `send(sent_ns, payload)`; `deliver(now_ns)` → payloads due."""

    def __init__(self, config: LinkConfig, rng: np.random.Generator, name: str = "") -> None:
        self.config = config
        self.name = name
        self._rng = rng
        self._queue: list[tuple[int, int, T]] = []
        self._order = 0
        self._burst_left = 0
        self._last_due_ns = -1
        self.stats = LinkStats()
        c = config
        if c.delay_sigma_s > 0.0 and c.delay_mean_s > 0.0:
            variance_ln = math.log1p((c.delay_sigma_s / c.delay_mean_s) ** 2)
            self._ln_sigma = math.sqrt(variance_ln)
            self._ln_mu = math.log(c.delay_mean_s) - 0.5 * variance_ln
        else:
            self._ln_sigma = 0.0
            self._ln_mu = 0.0

    def _delay_ns(self) -> int:
        c = self.config
        if self._ln_sigma > 0.0:
            delay_s = float(self._rng.lognormal(self._ln_mu, self._ln_sigma))
        else:
            delay_s = c.delay_mean_s
        delay_s = max(delay_s, c.delay_min_s)
        if c.delay_max_s > 0.0:
            delay_s = min(delay_s, c.delay_max_s)
        return round(delay_s * 1e9)

    def _lost(self) -> bool:
        c = self.config
        if self._burst_left > 0:
            self._burst_left -= 1
            return True
        if c.burst_probability > 0.0 and self._rng.random() < c.burst_probability:
            self._burst_left = c.burst_length - 1
            return True
        return c.loss_probability > 0.0 and bool(self._rng.random() < c.loss_probability)

    def _held_by_stall(self, due_ns: int) -> int:
        for stall in self.config.stalls:
            start_ns = round(stall.start_s * 1e9)
            end_ns = start_ns + round(stall.duration_s * 1e9)
            if start_ns <= due_ns < end_ns:
                return end_ns
        return due_ns

    def send(self, sent_ns: int, payload: T) -> None:
        """Put `payload` on the link at `sent_ns` (simulated ns)."""
        self.stats.sent += 1
        delay_ns = self._delay_ns()  # drawn for every message, so loss does not shift the rest
        if self._lost():
            self.stats.lost += 1
            return
        due_ns = self._held_by_stall(sent_ns + delay_ns)
        if self.config.in_order:
            due_ns = max(due_ns, self._last_due_ns)
            self._last_due_ns = due_ns
        self.stats.delay_max_ns = max(self.stats.delay_max_ns, due_ns - sent_ns)
        heapq.heappush(self._queue, (due_ns, self._order, payload))
        self._order += 1

    def deliver(self, now_ns: int) -> list[T]:
        """Every payload due at or before `now_ns`, by arrival (ties in send order)."""
        out: list[T] = []
        while self._queue and self._queue[0][0] <= now_ns:
            out.append(heapq.heappop(self._queue)[2])
        self.stats.delivered += len(out)
        return out

    @property
    def in_flight(self) -> int:
        return len(self._queue)


def link_rng(seed: int, link_index: int) -> np.random.Generator:
    """The generator of link `link_index` of a scenario seeded with `seed`."""
    return np.random.default_rng([seed, link_index])
