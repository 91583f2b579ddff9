"""The user wrench of `/franka/user_wrench` on its way from the node into the 1 kHz loop.

The node pushes every message with its send time (header stamp, this machine's wall clock)
into a `UserWrenchRing` in shared memory; the loop's `UserWrenchPlayout` applies each wrench
`delay_s` after it was sent. A wrench that waited in the node's executor for less than the delay
is therefore applied when it was due, not when the node got to it: a replayed push reaches the
mock robot with its recorded shape however the node process was scheduled (applied on arrival,
a node stall of a few tens of ms takes a visible share of a short push's impulse). A wrench
later than its due time is applied at once.
"""

from __future__ import annotations

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.user_wrench_intake import UserWrenchArrivals
from exucobot_bridge.shared_memory.spsc_ring import SpscRing

__all__ = ["CAPACITY", "UserWrenchArrivals", "UserWrenchPlayout", "UserWrenchRing"]
# UserWrenchArrivals moved to user_wrench_intake.py (the node side); importable here too

CAPACITY = 256  # ~1 s of wrenches at 250 Hz
RECORD_DTYPE = np.dtype([("stamp_ns", np.int64),  # wall clock: the send time
                         ("wrench_base", np.float64, (6,)),  # force N, torque N·m
                         ("spare", np.float64)])  # unused: 8 words, one 64-byte cache line
"""One record of the ring, 8-byte words (the SpscRing's float64 and int64 views of them)."""
RECORD_WORDS = RECORD_DTYPE.itemsize // 8
STAMP_WORD = int(RECORD_DTYPE.fields["stamp_ns"][1]) // 8  # type: ignore[index]
WRENCH_WORDS = slice(int(RECORD_DTYPE.fields["wrench_base"][1]) // 8,  # type: ignore[index]
                     int(RECORD_DTYPE.fields["wrench_base"][1]) // 8 + 6)  # type: ignore[index]


class UserWrenchRing(SpscRing):
    """SPSC ring of (send time, wrench in the base frame); one view per process."""

    def __init__(self, buffer: memoryview | bytearray, capacity: int = CAPACITY) -> None:
        super().__init__(buffer, capacity, RECORD_WORDS, "UserWrenchRing")

    @classmethod
    def nbytes(cls, capacity: int = CAPACITY, record_words: int = RECORD_WORDS) -> int:
        return SpscRing.nbytes(capacity, record_words)

    def push(self, stamp_ns: int, wrench_base: np.ndarray) -> bool:
        """Producer side: append; False (and counted) if the ring is full."""
        slot = self.reserve()
        if slot < 0:
            return False
        self.records[slot, WRENCH_WORDS] = wrench_base
        self.record_ints[slot, STAMP_WORD] = stamp_ns
        self.commit()
        return True


class UserWrenchPlayout:
    """Loop side: the wrench due at a wall time. delay_s ≥ 0: applied this long after it was
    sent; timeout_s > 0: a wrench due longer ago than this is over (hand released) → zero."""

    def __init__(self, ring: UserWrenchRing, delay_s: float, timeout_s: float) -> None:
        if not (np.isfinite(delay_s) and delay_s >= 0.0):
            raise ConfigError(f"user wrench delay must be >= 0 s, got {delay_s!r}")
        if not (np.isfinite(timeout_s) and timeout_s > 0.0):
            raise ConfigError(f"user wrench timeout must be > 0 s, got {timeout_s!r}")
        self._ring = ring
        self._delay_ns = round(delay_s * 1e9)
        self._timeout_ns = round(timeout_s * 1e9)
        self._wrench = np.zeros(6)
        self._due_ns: int | None = None
        self._zero = np.zeros(6)

    def wrench_at(self, now_wall_ns: int) -> np.ndarray:
        """The wrench (6,) [N, N·m] to apply now: the latest one due, zero when none is or the
        last one is older than the timeout. No allocation; the returned array is reused."""
        ring = self._ring
        while True:
            slot = ring.peek()
            if slot < 0:
                break
            due_ns = int(ring.record_ints[slot, STAMP_WORD]) + self._delay_ns
            if due_ns > now_wall_ns:
                break
            self._wrench[:] = ring.records[slot, WRENCH_WORDS]
            self._due_ns = due_ns
            ring.release()
        if self._due_ns is None or now_wall_ns - self._due_ns >= self._timeout_ns:
            return self._zero
        return self._wrench
