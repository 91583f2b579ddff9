"""Node side of `/exucobot/reference`: which arriving samples go into the loop's ring, which
stream they belong to, and what the status window reports about their arrival.

A sample stamped in another frame than the bridge's base frame is dropped (an empty frame is
taken as the base frame). The largest gap between two arrivals is kept per status window: the
transport's share of an underrun, as the bridge saw it. Samples the ring refused (the loop not
consuming) are counted with the loop's own drops. Time comes in as monotonic seconds.

Streams (`ReferenceSample.stream`, drawn by each run of mbs_sim):

* the first stream is followed;
* another stream while the followed one is live (a sample within `quiet_s`) is a second
  simulation publishing at the same time: its samples are refused, named;
* another stream once the followed one has been quiet for `quiet_s` is a restarted or replaced
  simulation: it becomes the followed stream, and the loop re-synchronises to it (its
  sequence starts again, which the streamer would otherwise take as late samples for good);
* within one stream (or without ids, stream 0), a sequence that starts again -- more than
  `RESTART_SEQUENCES` below the last after the stream was quiet -- is a restart too.
"""

from __future__ import annotations

from dataclasses import dataclass

QUIET_S = 0.5
"""How long a stream must have been silent before another one may replace it, s."""
RESTART_SEQUENCES = 100
"""A sequence this far below the last one, after a quiet spell, starts the stream again."""


@dataclass(frozen=True)
class IntakeDecision:
    """What to do with one arriving sample: `accept` it into the ring; first `resync` the loop
    to a new stream; `log` a line (level 'info' | 'warn'), or None."""

    accept: bool
    resync: bool = False
    log: str | None = None
    level: str = "warn"


_ACCEPT = IntakeDecision(True)


class ReferenceIntake:
    """Frame check, stream choice, arrival-gap maximum per status window, ring-full count."""

    def __init__(self, base_frame: str, quiet_s: float = QUIET_S) -> None:
        self.base_frame = base_frame
        self.quiet_s = quiet_s
        self.ring_full = 0
        """Samples the ring into the loop refused since the start."""
        self.refused_other_stream = 0
        """Samples of a second, concurrent stream refused since the start."""
        self.streams = 0
        """Streams followed since the start (restarts + 1)."""
        self._stream: int | None = None
        self._last_sequence = 0
        self._last_arrival_s: float | None = None
        self._last_accepted_s: float | None = None
        self._gap_max_s = 0.0

    def offer(self, sequence: int, frame_id: str, arrival_s: float,
              stream: int = 0) -> IntakeDecision:
        """Judge a sample's arrival (monotonic s) by frame and stream; see the module doc."""
        if self._last_arrival_s is not None:
            self._gap_max_s = max(self._gap_max_s, arrival_s - self._last_arrival_s)
        self._last_arrival_s = arrival_s
        if frame_id and frame_id != self.base_frame:
            return IntakeDecision(False, log=f"reference sample {sequence} in frame "
                                             f"'{frame_id}', expected '{self.base_frame}': dropped")
        last_s = self._last_accepted_s
        quiet = last_s is None or arrival_s - last_s >= self.quiet_s
        if self._stream is None:
            return self._follow(stream, sequence, arrival_s, resync=False)
        if stream != self._stream:
            if not quiet:
                self.refused_other_stream += 1
                return IntakeDecision(False, log=(
                    f"a second reference stream ({_name(stream)}, sample {sequence}) while "
                    f"{_name(self._stream)} is live: refused; stop the other simulation "
                    f"({self.refused_other_stream} samples refused)"))
            silent_s = arrival_s - (arrival_s if last_s is None else last_s)
            return self._follow(stream, sequence, arrival_s, resync=True, why=(
                f"{_name(self._stream)} has been quiet for {silent_s:.1f} s"))
        if quiet and sequence + RESTART_SEQUENCES < self._last_sequence:
            return self._follow(stream, sequence, arrival_s, resync=True, why=(
                f"its sequence started again ({self._last_sequence} -> {sequence})"))
        self._last_sequence = max(self._last_sequence, sequence)
        self._last_accepted_s = arrival_s
        return _ACCEPT

    def _follow(self, stream: int, sequence: int, arrival_s: float, resync: bool,
                why: str = "") -> IntakeDecision:
        self._stream = stream
        self._last_sequence = sequence
        self._last_accepted_s = arrival_s
        self.streams += 1
        if not resync:
            return _ACCEPT
        return IntakeDecision(True, resync=True, level="info", log=(
            f"new reference stream {_name(stream)} from sample {sequence} ({why}): the robot "
            "comes to rest and re-synchronises to it"))

    def refused_by_ring(self) -> None:
        """The loop's ring was full for a sample `offer` let through."""
        self.ring_full += 1

    def take_arrival_gap_max_s(self) -> float:
        """The largest arrival gap (s) since the last call (0 before two arrivals): one status
        window's, which the call closes."""
        gap, self._gap_max_s = self._gap_max_s, 0.0
        return gap


def _name(stream: int) -> str:
    return f"stream {stream:016x}" if stream else "the stream without id"
