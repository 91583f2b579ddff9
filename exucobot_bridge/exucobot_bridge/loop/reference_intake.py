"""Node side of `/exucobot/reference`: which arriving samples go into the loop's ring, and what the
status window reports about their arrival.

A sample stamped in another frame than the bridge's base frame is dropped (an empty frame is
taken as the base frame). The largest gap between two arrivals is kept per status window: the
transport's share of an underrun, as the bridge saw it. Samples the ring refused (the loop not
consuming) are counted with the loop's own drops. Time comes in as monotonic seconds.
"""

from __future__ import annotations


class ReferenceIntake:
    """Frame check, arrival-gap maximum per status window, ring-full count."""

    def __init__(self, base_frame: str) -> None:
        self.base_frame = base_frame
        self.ring_full = 0
        """Samples the ring into the loop refused since the start."""
        self._last_arrival_s: float | None = None
        self._gap_max_s = 0.0

    def offer(self, sequence: int, frame_id: str, arrival_s: float) -> str | None:
        """Record a sample's arrival (monotonic s); None if it goes to the loop, else why it is
        dropped, naming the sample and both frames."""
        if self._last_arrival_s is not None:
            self._gap_max_s = max(self._gap_max_s, arrival_s - self._last_arrival_s)
        self._last_arrival_s = arrival_s
        if frame_id and frame_id != self.base_frame:
            return (f"reference sample {sequence} in frame '{frame_id}', expected "
                    f"'{self.base_frame}': dropped")
        return None

    def refused_by_ring(self) -> None:
        """The loop's ring was full for a sample `offer` let through."""
        self.ring_full += 1

    def take_arrival_gap_max_s(self) -> float:
        """The largest arrival gap (s) since the last call (0 before two arrivals): one status
        window's, which the call closes."""
        gap, self._gap_max_s = self._gap_max_s, 0.0
        return gap
