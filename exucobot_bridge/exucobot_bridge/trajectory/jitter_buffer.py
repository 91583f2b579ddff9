"""Consumer-side FIFO of reference samples, ordered by sequence, with bounded capacity.

Lives entirely in the 1 kHz loop process (samples arrive through `SampleRing`), so it needs no
locks. Duplicates (a sequence already buffered or just played) and late samples (older than the
last one played) are dropped and counted; when full, the oldest sample is dropped and counted.
"""

from __future__ import annotations

import bisect
import enum

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.reference_sample import ReferenceSample


class InsertResult(enum.Enum):
    """Outcome of `JitterBuffer.insert`."""

    ACCEPTED = "accepted"
    ACCEPTED_DROPPED_OLDEST = "accepted, oldest dropped (overflow)"
    DUPLICATE = "duplicate"
    LATE = "late"


class JitterBuffer:
    """Bounded, sequence-ordered buffer; `capacity` ≥ 1 samples."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ConfigError(f"JitterBuffer capacity must be >= 1, got {capacity}")
        self.capacity = capacity
        self._sequences: list[int] = []
        self._samples: list[ReferenceSample] = []
        self.last_popped_sequence: int | None = None
        self.duplicates = 0
        self.late = 0
        self.dropped_overflow = 0

    def __len__(self) -> int:
        return len(self._samples)

    def clear(self) -> None:
        """Drop everything buffered (not counted) and forget the played sequence."""
        self._sequences.clear()
        self._samples.clear()
        self.last_popped_sequence = None

    def insert(self, sample: ReferenceSample) -> InsertResult:
        """Insert `sample` at its sequence position."""
        seq = sample.sequence
        last = self.last_popped_sequence
        if last is not None and seq <= last:
            if seq == last:
                self.duplicates += 1
                return InsertResult.DUPLICATE
            self.late += 1
            return InsertResult.LATE
        i = bisect.bisect_left(self._sequences, seq)
        if i < len(self._sequences) and self._sequences[i] == seq:
            self.duplicates += 1
            return InsertResult.DUPLICATE
        self._sequences.insert(i, seq)
        self._samples.insert(i, sample)
        if len(self._samples) > self.capacity:
            self._sequences.pop(0)
            self._samples.pop(0)
            self.dropped_overflow += 1
            return InsertResult.ACCEPTED_DROPPED_OLDEST
        return InsertResult.ACCEPTED

    def upcoming(self) -> tuple[ReferenceSample, ...]:
        """The buffered samples in playout order (oldest first), without removing them."""
        return tuple(self._samples)

    def peek(self) -> ReferenceSample | None:
        """Oldest buffered sample without removing it."""
        return self._samples[0] if self._samples else None

    def pop(self) -> ReferenceSample | None:
        """Remove and return the oldest sample (None if empty)."""
        if not self._samples:
            return None
        self._sequences.pop(0)
        sample = self._samples.pop(0)
        self.last_popped_sequence = sample.sequence
        return sample
