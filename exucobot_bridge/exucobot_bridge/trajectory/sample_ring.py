"""Lock-free single-producer/single-consumer ring of reference samples over a caller's buffer.

The producer is the ROS node process receiving samples, the consumer the 1 kHz loop process;
the ring mechanics (layout, ordering, full ring) are `SpscRing`'s (spsc_ring.py). Full ring:
`push` returns False and the producer counts the drop; the jitter buffer behind the consumer
applies the drop-oldest policy with its own, smaller capacity.

Python < 3.13: a process that attaches to an existing `SharedMemory` by name registers it with
its own resource tracker, which unlinks the segment when that process exits; attachers should
call `multiprocessing.resource_tracker.unregister(shm._name, "shared_memory")`.
"""

from __future__ import annotations

import numpy as np

from exucobot_bridge.shared_memory.spsc_ring import SpscRing
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

RECORD_DTYPE = np.dtype([
    ("sequence", np.int64), ("sim_time_s", np.float64), ("duration_s", np.float64),
    ("stamp_ns", np.int64), ("position_base_m", np.float64, (3,)),
    ("velocity_base_m_s", np.float64, (3,)), ("acceleration_base_m_s2", np.float64, (3,)),
    ("jerk_base_m_s3", np.float64, (3,))])
"""One record of the ring, 8-byte words (the SpscRing's float64 and int64 views of them)."""
RECORD_WORDS = RECORD_DTYPE.itemsize // 8
_SEQUENCE, _SIM_TIME, _DURATION, _STAMP, _POS, _VEL, _ACC, _JERK = (
    int(RECORD_DTYPE.fields[name][1]) // 8 for name in RECORD_DTYPE.names or ())  # type: ignore[index]


class SampleRing(SpscRing):
    """SPSC ring of ReferenceSample; create one view per process over the same buffer.

    buffer: writable buffer of at least `SampleRing.nbytes(capacity)` bytes, zero-filled when
    the ring is created (shared memory is). capacity: number of records (≥ 1).
    """

    def __init__(self, buffer: memoryview | bytearray, capacity: int) -> None:
        super().__init__(buffer, capacity, RECORD_WORDS, "SampleRing")

    @classmethod
    def nbytes(cls, capacity: int, record_words: int = RECORD_WORDS) -> int:
        """Bytes of buffer needed for `capacity` records."""
        return SpscRing.nbytes(capacity, record_words)

    def push(self, sample: ReferenceSample) -> bool:
        """Producer side: append `sample`; False (and counted) if the ring is full."""
        slot = self.reserve()
        if slot < 0:
            return False
        record = self.records[slot]
        record[_SIM_TIME] = sample.sim_time_s
        record[_DURATION] = sample.duration_s
        record[_POS : _POS + 3] = sample.position_base_m
        record[_VEL : _VEL + 3] = sample.velocity_base_m_s
        record[_ACC : _ACC + 3] = sample.acceleration_base_m_s2
        record[_JERK : _JERK + 3] = sample.jerk_base_m_s3
        ints = self.record_ints[slot]
        ints[_SEQUENCE] = sample.sequence
        ints[_STAMP] = sample.stamp_ns
        self.commit()
        return True

    def pop_into(self, out: np.ndarray) -> bool:
        """Consumer side: copy the oldest record into `out` (float64, RECORD_WORDS), no allocation.

        Its words are a RECORD_DTYPE record (`out.view(RECORD_DTYPE)[0]["sequence"]`). Returns
        False if the ring is empty.
        """
        slot = self.peek()
        if slot < 0:
            return False
        out[:] = self.records[slot]
        self.release()  # release the slot only after the copy
        return True

    def pop(self) -> ReferenceSample | None:
        """Consumer side: remove and return the oldest sample, or None if empty."""
        slot = self.peek()
        if slot < 0:
            return None
        r = self.records[slot].tolist()
        ints = self.record_ints[slot]
        sample = ReferenceSample(
            int(ints[_SEQUENCE]),
            r[_SIM_TIME],
            r[_DURATION],
            int(ints[_STAMP]),
            (r[_POS], r[_POS + 1], r[_POS + 2]),
            (r[_VEL], r[_VEL + 1], r[_VEL + 2]),
            (r[_ACC], r[_ACC + 1], r[_ACC + 2]),
            (r[_JERK], r[_JERK + 1], r[_JERK + 2]),
        )
        self.release()
        return sample
