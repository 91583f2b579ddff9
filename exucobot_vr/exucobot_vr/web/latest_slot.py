"""LatestSlot: the newest frame waiting for one client; an older untaken frame is dropped.

A slow client therefore shows fewer frames, never older ones, and never holds up the node or
another client: the publisher only ever replaces what waits in the slot.
"""

from __future__ import annotations

from typing import Generic, TypeVar

T = TypeVar("T")


class LatestSlot(Generic[T]):
    def __init__(self) -> None:
        self._value: T | None = None
        self.offered = 0
        self.taken = 0
        self.dropped = 0
        """Frames replaced before the client's sender took them."""

    def offer(self, value: T) -> None:
        if self._value is not None:
            self.dropped += 1
        self._value = value
        self.offered += 1

    def take(self) -> T | None:
        """The newest frame not taken yet (None if there is none); empties the slot."""
        value, self._value = self._value, None
        if value is not None:
            self.taken += 1
        return value
