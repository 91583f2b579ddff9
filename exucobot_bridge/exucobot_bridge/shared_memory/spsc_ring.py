"""Lock-free single-producer/single-consumer ring of fixed-size float64 records over a buffer.

The buffer may be a `multiprocessing.shared_memory.SharedMemory(...).buf`, so the producer (a
ROS node process) and the consumer (the 1 kHz loop process) can live in different processes.
Layout, all little-endian 8-byte words:

    word 0        head: number of records ever pushed (written by the producer only)
    word 8        tail: number of records ever popped (written by the consumer only)
    word 16 ...   capacity records of `record_words` words each

Indices are kept on separate 64-byte lines so the two sides do not write the same cache line.
A record is written completely before `head` is advanced, and read completely before `tail`
is advanced; each index is one aligned 8-byte store. This relies on the stores becoming visible
in program order, which x86-64 guarantees (TSO); weakly ordered CPUs (ARM) would need a fence.

Full ring: the producer's `reserve` returns -1 and counts the drop (the producer cannot drop the
oldest record without writing `tail`).

Typed rings (trajectory/sample_ring.py, loop/user_wrench_playout.py) write and read the records
through `records` / `record_ints` between `reserve`/`commit` and `peek`/`release`.
"""

from __future__ import annotations

import numpy as np

from exucobot_bridge.errors import ConfigError

_HEADER_WORDS = 16  # head at word 0, tail at word 8: two 64-byte lines
_HEAD, _TAIL = 0, 8


class SpscRing:
    """SPSC ring; create one view per process over the same buffer.

    buffer: writable buffer of at least `nbytes(capacity, record_words)` bytes, zero-filled
    when the ring is created (shared memory is). capacity: number of records (≥ 1).
    """

    def __init__(self, buffer: memoryview | bytearray, capacity: int, record_words: int,
                 name: str = "SpscRing") -> None:
        if capacity < 1:
            raise ConfigError(f"{name} capacity must be >= 1, got {capacity}")
        needed = self.nbytes(capacity, record_words)
        if len(buffer) < needed:
            raise ConfigError(
                f"{name} buffer has {len(buffer)} bytes; capacity {capacity} needs {needed}")
        self.capacity = capacity
        self._index = np.ndarray((_HEADER_WORDS,), dtype=np.int64, buffer=buffer)
        self.records = np.ndarray((capacity, record_words), dtype=np.float64, buffer=buffer,
                                  offset=_HEADER_WORDS * 8)
        self.record_ints = self.records.view(np.int64)
        self.dropped_full = 0  # producer-side count of pushes refused because the ring was full

    @staticmethod
    def nbytes(capacity: int, record_words: int) -> int:
        """Bytes of buffer needed for `capacity` records of `record_words` words."""
        return (_HEADER_WORDS + capacity * record_words) * 8

    def __len__(self) -> int:
        return int(self._index[_HEAD] - self._index[_TAIL])

    # --- producer side ---------------------------------------------------------------------
    def reserve(self) -> int:
        """The slot to write the next record into, or -1 (counted) if the ring is full."""
        head = int(self._index[_HEAD])
        if head - int(self._index[_TAIL]) >= self.capacity:
            self.dropped_full += 1
            return -1
        return head % self.capacity

    def commit(self) -> None:
        """Publish the reserved record: one aligned 8-byte store, after the record."""
        self._index[_HEAD] = int(self._index[_HEAD]) + 1

    # --- consumer side ---------------------------------------------------------------------
    def peek(self) -> int:
        """The slot of the oldest record (still owned by the ring), or -1 if empty."""
        tail = int(self._index[_TAIL])
        if tail == int(self._index[_HEAD]):
            return -1
        return tail % self.capacity

    def release(self) -> None:
        """Remove the oldest record, after it was read."""
        self._index[_TAIL] = int(self._index[_TAIL]) + 1

    def take_all(self) -> np.ndarray:
        """Remove every record, oldest first, returned as an (n, record_words) copy (one read
        of `head`, then the records, then one store of `tail`)."""
        tail = int(self._index[_TAIL])
        head = int(self._index[_HEAD])
        out = self.records[(tail + np.arange(head - tail)) % self.capacity]
        self._index[_TAIL] = head
        return out
