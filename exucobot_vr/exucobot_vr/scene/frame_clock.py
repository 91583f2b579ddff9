"""FrameClock: when the mirror draws a frame, which state each frame shows, and when it is stale.

What vr_sync decides, without ROS; time is passed in as integer ns (vr_sync passes the wall
clock, which the simulation's publish stamps also use; a test passes a virtual clock):

* **which state is shown**: every received state that fits the local model is offered to the
  :class:`~exucobot_vr.scene.state_gate.StateGate` on arrival; a state older than the one
  accepted last is never shown. With ``apply_on_arrival`` an accepted state is shown at once
  (the caller applies it and the renderer redraws); otherwise the next frame shows the newest
  accepted state and the states accepted in between are skipped.
* **when a frame is drawn**: frames are due every ``frame_period_ns`` (1 / vr_fps) from the
  first frame. A frame drawn a whole period or more after it was due counts the frames that
  were never drawn (``missed_frames``) and takes the place of the latest one that was due,
  as a ROS timer skips missed periods.
* **how far behind a frame is**: :func:`frames_behind` -- the age of the shown state at the
  frame (frame time minus the state's publish stamp), less a link delay the caller knows of, in
  frame periods.
* **stale**: the gate's decision, taken at every frame; a change is reported once, in the
  frame where it happens, and a stale view is worth a warning unless it is the start (no state
  yet).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.frame_log import FrameLog
from exucobot_vr.scene.state_gate import GateCounters, StateGate

T = TypeVar("T")


@dataclass(frozen=True)
class FrameClockConfig:
    """frame_period_ns: time between two frames (1 / vr_fps), ns. stale_after_s: no accepted
    state for longer than this is stale (the liveliness lease by default), s.
    apply_on_arrival: show an accepted state at once (True) or at the next frame (False)."""

    frame_period_ns: int
    stale_after_s: float
    apply_on_arrival: bool = True

    def __post_init__(self) -> None:
        if (not isinstance(self.frame_period_ns, int) or isinstance(self.frame_period_ns, bool)
                or self.frame_period_ns <= 0):
            raise VrConfigError(f"frame_period_ns={self.frame_period_ns!r} must be a whole "
                                "number of ns > 0")
        if not self.stale_after_s > 0.0:
            raise VrConfigError(f"stale_after_s={self.stale_after_s!r} must be > 0")

    @classmethod
    def at_fps(cls, vr_fps: float, stale_after_s: float,
               apply_on_arrival: bool = True) -> FrameClockConfig:
        """Frames at ``vr_fps`` Hz (the period rounded to whole ns)."""
        if not vr_fps > 0.0:
            raise VrConfigError(f"vr_fps={vr_fps!r} must be > 0 Hz")
        return cls(round(1e9 / vr_fps), stale_after_s, apply_on_arrival)


@dataclass(frozen=True)
class Arrival(Generic[T]):
    """A received state: its integration step, the simulation's publish stamp (ns), when it was
    received (ns), its simulated time (s), what the caller applies (``payload``) and its run."""

    step: int
    stamp_ns: int
    receive_ns: int
    sim_time_s: float
    payload: T
    stream: int = 0
    """The simulation run (MbsState.stream); 0 when not given."""


@dataclass(frozen=True)
class Shown:
    """The state on screen: its step, publish stamp (ns), and when it was applied (ns)."""

    step: int
    stamp_ns: int
    applied_ns: int


@dataclass(frozen=True)
class StaleChange:
    """The view turned stale (``stale``) or live in this frame. ``text`` says why ("no MbsState
    yet", "no MbsState for 1.2 s"); ``warn``: a stale view after states had been live."""

    stale: bool
    text: str
    warn: bool


@dataclass(frozen=True)
class Frame(Generic[T]):
    """One drawn frame. index: its place on the frame schedule (0 = the first frame).
    frame_ns: when it was drawn. apply: the state to apply before drawing (only without
    apply_on_arrival). shown: the state it shows, None before the first. stale: the view is
    stale. stale_change: set in the frame where stale changes. missed_frames: frames that were
    due since the previous one and never drawn."""

    index: int
    frame_ns: int
    apply: T | None
    shown: Shown | None
    stale: bool
    stale_change: StaleChange | None
    missed_frames: int

    @property
    def age_ns(self) -> int | None:
        """Frame time minus the shown state's publish stamp, ns; None before the first state."""
        return None if self.shown is None else self.frame_ns - self.shown.stamp_ns


@dataclass(frozen=True)
class FrameCounters:
    """frames: frames drawn. missed_frames: frames due but never drawn. stale_frames: frames
    drawn while stale. skipped_states: accepted states no frame showed (without
    apply_on_arrival, a newer one arrived before the frame)."""

    frames: int = 0
    missed_frames: int = 0
    stale_frames: int = 0
    skipped_states: int = 0


def frames_behind(frame_ns: int, shown_stamp_ns: int, frame_period_ns: int,
                  link_delay_ns: int = 0) -> float:
    """How many frame periods the state a frame shows is behind the simulation: (frame time -
    the state's publish stamp - ``link_delay_ns``) / ``frame_period_ns``. ``link_delay_ns`` is a
    delay the caller knows the link adds (a relay, a modelled network), so that what remains is
    the mirror's own lag: waiting for the next state and for the frame."""
    return (frame_ns - shown_stamp_ns - link_delay_ns) / frame_period_ns


class FrameClock(Generic[T]):
    """The mirror's frame clock and state selection; ``receive`` each state, ``frame`` at every
    render tick, both with the time in ns. Records what it shows in ``log``."""

    def __init__(self, config: FrameClockConfig) -> None:
        self.config = config
        self.gate = StateGate(config.stale_after_s)
        self.log = FrameLog()
        self._pending: Arrival[T] | None = None
        self._shown: Shown | None = None
        self._first_frame_ns: int | None = None
        self._next_index = 0
        self._stale: bool | None = None
        self._counts = dict.fromkeys(("frames", "missed_frames", "stale_frames",
                                      "skipped_states"), 0)

    def receive(self, arrival: Arrival[T]) -> T | None:
        """Offer a received state (one that fits the local model). Returns its payload when it
        is to be applied now (accepted, with apply_on_arrival), else None (refused by the gate,
        or held for the next frame)."""
        if not self.gate.offer(arrival.step, arrival.receive_ns, arrival.stream):
            return None
        if not self.config.apply_on_arrival:
            if self._pending is not None:
                self._counts["skipped_states"] += 1
            self._pending = arrival
            return None
        self._show(arrival, arrival.receive_ns)
        return arrival.payload

    def liveliness_lost(self) -> None:
        """The simulation's writer lost liveliness: stale from the next frame on."""
        self.gate.liveliness_lost()

    def frame(self, now_ns: int) -> Frame[T]:
        """Draw a frame at ``now_ns``: what it applies, shows, and whether the view is stale."""
        period = self.config.frame_period_ns
        if self._first_frame_ns is None:
            self._first_frame_ns = now_ns
        # the frame takes the place of the latest frame due by now, and no earlier than the
        # next one on the schedule
        due_index = (now_ns - self._first_frame_ns) // period
        index = max(self._next_index, due_index)
        missed = index - self._next_index
        self._next_index = index + 1

        apply: T | None = None
        pending, self._pending = self._pending, None
        if pending is not None:
            self._show(pending, now_ns)
            apply = pending.payload
        self.log.tick(now_ns)

        stale = self.gate.is_stale(now_ns)
        change: StaleChange | None = None
        if stale != self._stale:
            age_s = self.gate.age_s(now_ns)
            text = "no MbsState yet" if age_s is None else f"no MbsState for {age_s:.1f} s"
            change = StaleChange(stale, text, warn=stale and self._stale is not None)
            self._stale = stale
        self._counts["frames"] += 1
        self._counts["missed_frames"] += missed
        if stale:
            self._counts["stale_frames"] += 1
            self.log.stale_frames += 1
        return Frame(index, now_ns, apply, self._shown, stale, change, missed)

    def next_frame_ns(self) -> int | None:
        """When the next frame is due on the schedule; None before the first frame."""
        if self._first_frame_ns is None:
            return None
        return self._first_frame_ns + self._next_index * self.config.frame_period_ns

    @property
    def shown(self) -> Shown | None:
        return self._shown

    @property
    def counters(self) -> FrameCounters:
        return FrameCounters(**self._counts)

    @property
    def gate_counters(self) -> GateCounters:
        return self.gate.counters

    def _show(self, arrival: Arrival[T], now_ns: int) -> None:
        self._shown = Shown(arrival.step, arrival.stamp_ns, now_ns)
        self.log.add(now_ns, arrival.stamp_ns, arrival.receive_ns, arrival.step,
                     arrival.sim_time_s)
