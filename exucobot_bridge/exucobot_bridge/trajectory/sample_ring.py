"""Lock-free single-producer/single-consumer ring of reference samples over a caller's buffer.

The buffer may be a `multiprocessing.shared_memory.SharedMemory(...).buf`, so the producer (the
ROS node process receiving samples) and the consumer (the 1 kHz loop process) can live in
different processes. Layout, all little-endian 8-byte words:

    word 0        head: number of records ever pushed (written by the producer only)
    word 8        tail: number of records ever popped (written by the consumer only)
    word 16 ...   capacity records of RECORD_WORDS words each

Indices are kept on separate 64-byte lines so the two sides do not write the same cache line.
A record is written completely before `head` is advanced, and read completely before `tail`
is advanced; each index is one aligned 8-byte store. This relies on the stores becoming visible
in program order, which x86-64 guarantees (TSO); weakly ordered CPUs (ARM) would need a fence.

Full ring: `push` returns False and the producer counts the drop (the producer cannot drop the
oldest record without writing `tail`); the jitter buffer behind the consumer applies the
drop-oldest policy with its own, smaller capacity.

Python < 3.13: a process that attaches to an existing `SharedMemory` by name registers it with
its own resource tracker, which unlinks the segment when that process exits; attachers should
call `multiprocessing.resource_tracker.unregister(shm._name, "shared_memory")`.
"""

from __future__ import annotations

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

RECORD_WORDS = 16
_HEADER_WORDS = 16  # head at word 0, tail at word 8: two 64-byte lines
_SEQUENCE, _SIM_TIME, _DURATION, _STAMP, _POS, _VEL, _ACC, _JERK = 0, 1, 2, 3, 4, 7, 10, 13


class SampleRing:
    """SPSC ring; create one view per process over the same buffer.

    buffer: writable buffer of at least `SampleRing.nbytes(capacity)` bytes, zero-filled when
    the ring is created (shared memory is). capacity: number of records (≥ 1).
    """

    def __init__(self, buffer: memoryview | bytearray, capacity: int) -> None:
        if capacity < 1:
            raise ConfigError(f"SampleRing capacity must be >= 1, got {capacity}")
        needed = self.nbytes(capacity)
        if len(buffer) < needed:
            raise ConfigError(
                f"SampleRing buffer has {len(buffer)} bytes; capacity {capacity} needs {needed}"
            )
        self.capacity = capacity
        self._index = np.ndarray((_HEADER_WORDS,), dtype=np.int64, buffer=buffer)
        self._records = np.ndarray(
            (capacity, RECORD_WORDS), dtype=np.float64, buffer=buffer, offset=_HEADER_WORDS * 8
        )
        self._record_ints = self._records.view(np.int64)
        self.dropped_full = 0  # producer-side count of pushes refused because the ring was full

    @classmethod
    def nbytes(cls, capacity: int) -> int:
        """Bytes of buffer needed for `capacity` records."""
        return (_HEADER_WORDS + capacity * RECORD_WORDS) * 8

    def __len__(self) -> int:
        return int(self._index[0] - self._index[8])

    def push(self, sample: ReferenceSample) -> bool:
        """Producer side: append `sample`; False (and counted) if the ring is full."""
        head = int(self._index[0])
        if head - int(self._index[8]) >= self.capacity:
            self.dropped_full += 1
            return False
        slot = head % self.capacity
        record = self._records[slot]
        record[_SIM_TIME] = sample.sim_time_s
        record[_DURATION] = sample.duration_s
        record[_POS : _POS + 3] = sample.position_base_m
        record[_VEL : _VEL + 3] = sample.velocity_base_m_s
        record[_ACC : _ACC + 3] = sample.acceleration_base_m_s2
        record[_JERK : _JERK + 3] = sample.jerk_base_m_s3
        ints = self._record_ints[slot]
        ints[_SEQUENCE] = sample.sequence
        ints[_STAMP] = sample.stamp_ns
        self._index[0] = head + 1  # publish: one aligned 8-byte store, after the record
        return True

    def pop_into(self, out: np.ndarray) -> bool:
        """Consumer side: copy the oldest record into `out` (float64, RECORD_WORDS), no allocation.

        Sequence and stamp are stored as int64 bit patterns; read them with
        `out.view(np.int64)[0]` and `[3]`. Returns False if the ring is empty.
        """
        tail = int(self._index[8])
        if tail == int(self._index[0]):
            return False
        out[:] = self._records[tail % self.capacity]
        self._index[8] = tail + 1  # release the slot only after the copy
        return True

    def pop(self) -> ReferenceSample | None:
        """Consumer side: remove and return the oldest sample, or None if empty."""
        tail = int(self._index[8])
        if tail == int(self._index[0]):
            return None
        slot = tail % self.capacity
        r = self._records[slot].tolist()
        ints = self._record_ints[slot]
        sample = ReferenceSample(
            int(ints[_SEQUENCE]),
            r[_SIM_TIME],
            r[_DURATION],
            int(ints[_STAMP]),
            (r[4], r[5], r[6]),
            (r[7], r[8], r[9]),
            (r[10], r[11], r[12]),
            (r[13], r[14], r[15]),
        )
        self._index[8] = tail + 1
        return sample
