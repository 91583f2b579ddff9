"""StateGate: which received states the mirror shows, and when the view is stale.

Rules (time is passed in, ns):

* a state of another simulation run (`stream`, drawn by each run of mbs_sim) is a restart
  when the followed run is stale or lost its writer, and is refused (counted `other_stream`)
  while the followed run is live: a second simulation publishing at the same time;
* within a run, a state whose step is not newer than the last accepted one is dropped
  (best-effort DDS can reorder; a stale state is never shown), unless it is far older or the
  writer's lease expired since -- the simulation restarted (states without a run id);
* the view is stale when no state was accepted for longer than ``stale_after_s`` (the
  liveliness lease by default) or the writer's liveliness was lost; the last valid state stays
  on screen, and the next accepted state clears the stale mark.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from exucobot_vr.errors import VrConfigError

RESTART_STEPS = 1000
"""A step this many steps older than the last accepted one is a restart of the simulation."""


@dataclass(frozen=True)
class GateCounters:
    accepted: int = 0
    out_of_order: int = 0
    restarts: int = 0
    stale_episodes: int = 0
    other_stream: int = 0


@dataclass
class StateGate:
    stale_after_s: float
    _last_step: int | None = None
    _stream: int | None = None
    _last_accept_ns: int | None = None
    _liveliness_lost: bool = False
    _was_stale: bool = False
    _counters: dict[str, int] = field(default_factory=lambda: dict.fromkeys(
        ("accepted", "out_of_order", "restarts", "stale_episodes", "other_stream"), 0))

    def __post_init__(self) -> None:
        if not self.stale_after_s > 0.0:
            raise VrConfigError(f"stale_after_s={self.stale_after_s!r} must be > 0")

    def offer(self, step: int, now_ns: int, stream: int = 0) -> bool:
        """True if a state with integration step ``step`` of run ``stream`` (0: not given)
        received at ``now_ns`` is shown."""
        last = self._last_step
        if self._stream is not None and stream != self._stream:
            if not self._liveliness_lost and not self._stale_at(now_ns):
                self._counters["other_stream"] += 1
                return False
            self._counters["restarts"] += 1
        elif last is not None and step <= last:
            # an older step is a late state of the same run; without run ids, unless it is far
            # older or the writer's lease expired since (a restart after a short first run)
            if stream or (last - step < RESTART_STEPS and not self._liveliness_lost):
                self._counters["out_of_order"] += 1
                return False
            self._counters["restarts"] += 1
        self._last_step = step
        self._stream = stream
        self._last_accept_ns = now_ns
        self._liveliness_lost = False
        self._counters["accepted"] += 1
        return True

    def liveliness_lost(self) -> None:
        """The simulation's writer lost liveliness (DDS lease expired): stale at once."""
        self._liveliness_lost = True

    def is_stale(self, now_ns: int) -> bool:
        """Stale (no state yet, none for ``stale_after_s``, or liveliness lost) at ``now_ns``;
        counts each transition into stale once."""
        stale = self._liveliness_lost or self._stale_at(now_ns)
        if stale and not self._was_stale and self._last_accept_ns is not None:
            self._counters["stale_episodes"] += 1
        self._was_stale = stale
        return stale

    def _stale_at(self, now_ns: int) -> bool:
        return (self._last_accept_ns is None
                or (now_ns - self._last_accept_ns) * 1e-9 > self.stale_after_s)

    def age_s(self, now_ns: int) -> float | None:
        """Seconds since the last accepted state, None before the first."""
        if self._last_accept_ns is None:
            return None
        return (now_ns - self._last_accept_ns) * 1e-9

    @property
    def counters(self) -> GateCounters:
        return GateCounters(**self._counters)
