"""A single-writer "latest value" slot of float64 words over a caller's buffer (seqlock).

The writer bumps the sequence word to odd, writes the record, bumps it to even. A reader copies
the record between two reads of the sequence and retries while they differ or are odd, so it
never sees a torn record. No locks, no allocation on the writer side. Like SampleRing, this
relies on x86-64's in-order store visibility (TSO).
"""

from __future__ import annotations

import time

import numpy as np

from exucobot_bridge.errors import ConfigError


class SlotReadError(RuntimeError):
    """The slot's writer stopped in the middle of a write (it died or hangs there)."""


class SeqlockSlot:
    """`words` float64 values plus a sequence counter; one writer, any number of readers."""

    def __init__(self, buffer: memoryview | bytearray, words: int) -> None:
        if words < 1:
            raise ConfigError(f"SeqlockSlot words must be >= 1, got {words}")
        if len(buffer) < self.nbytes(words):
            raise ConfigError(f"SeqlockSlot buffer has {len(buffer)} bytes, needs "
                              f"{self.nbytes(words)} for {words} words")
        self.words = words
        self._seq = np.ndarray((1,), dtype=np.int64, buffer=buffer)
        self.record = np.ndarray((words,), dtype=np.float64, buffer=buffer, offset=64)
        """The writer fills this in place between `begin_write()` and `end_write()`."""

    @staticmethod
    def nbytes(words: int) -> int:
        return 64 + 8 * words

    @property
    def version(self) -> int:
        """Completed writes so far (0 = never written)."""
        return int(self._seq[0]) // 2

    def begin_write(self) -> None:
        self._seq[0] += 1

    def end_write(self) -> None:
        self._seq[0] += 1

    def write(self, values: np.ndarray) -> None:
        self._seq[0] += 1
        self.record[: len(values)] = values
        self._seq[0] += 1

    def read_into(self, out: np.ndarray, timeout_s: float = 0.05) -> int:
        """Copy the latest complete record into `out`; return its version (0 = never written).

        Retries while the writer is mid-write or completed a write during the copy. As long as
        the sequence moves the writer is alive, and a reader it overtook (one descheduled on a
        loaded machine, or slow) simply tries again. SlotReadError only when one write stays in
        progress, the sequence odd and unchanged, for `timeout_s`: the writer stopped mid-write.
        Yields the CPU between attempts on a write in progress.
        """
        stuck_at = -1
        stuck_since = 0.0
        while True:
            before = int(self._seq[0])
            if before % 2 == 0:
                out[:] = self.record[: len(out)]
                if int(self._seq[0]) == before:
                    return before // 2
                continue  # overtaken by a complete write: the next copy sees a newer one
            now = time.monotonic()
            if before != stuck_at:
                stuck_at, stuck_since = before, now
            elif now - stuck_since > timeout_s:
                raise SlotReadError(f"seqlock slot mid-write for {timeout_s * 1e3:.0f} ms "
                                    f"(sequence {before}): its writer stopped mid-write")
            time.sleep(0)
