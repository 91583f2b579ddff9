"""The loop's external wrench of every tick, kept for the node, so `/franka/external_wrench`
has no gap when the node was starved.

The node publishes the wrench at `wrench_rate_hz` from the loop's latest state (the freshest
value, no added delay). A node that gets no CPU for longer than a period used to publish
nothing for that time: a short push (a few hundred ms) could vanish from the topic, from
mbs_sim's input and from the recording. The loop therefore also pushes each tick's wrench
(wall-clock stamp, base frame, what the state slot carries) into a `WrenchHistoryRing`; at each
publication the node drains the ring and `WrenchGapFill` picks, from what it drained, one
wrench per period for any time the node missed, oldest first, before the latest one. In steady
state it picks none: the stream is the one published before.

`WrenchHistoryRing` holds HISTORY_CAPACITY ticks (2 s at 1 kHz); a node starved for longer
loses the oldest part of the gap (the ring refuses new records when full, counted in
`dropped_full`), and the fill starts where the ring has records again.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.shared_memory.spsc_ring import SpscRing

HISTORY_CAPACITY = 2048
RECORD_DTYPE = np.dtype([("stamp_ns", np.int64),  # wall clock
                         ("wrench_base", np.float64, (6,)),  # force N, torque N·m
                         ("spare", np.float64)])  # unused: 8 words, one 64-byte cache line
"""One record of the ring, 8-byte words (the SpscRing's float64 and int64 views of them)."""
RECORD_WORDS = RECORD_DTYPE.itemsize // 8
STAMP_WORD = int(RECORD_DTYPE.fields["stamp_ns"][1]) // 8  # type: ignore[index]
WRENCH_WORDS = slice(int(RECORD_DTYPE.fields["wrench_base"][1]) // 8,  # type: ignore[index]
                     int(RECORD_DTYPE.fields["wrench_base"][1]) // 8 + 6)  # type: ignore[index]


class StampedWrenchRing(SpscRing):
    """SPSC ring of (wall-clock ns, wrench in the base frame): the node → loop user wrenches
    (`UserWrenchRing`) and the loop → node history (`WrenchHistoryRing`)."""

    def __init__(self, buffer: memoryview | bytearray, capacity: int, name: str) -> None:
        super().__init__(buffer, capacity, RECORD_WORDS, name)

    @classmethod
    def nbytes(cls, capacity: int, record_words: int = RECORD_WORDS) -> int:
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


class WrenchHistoryRing(StampedWrenchRing):
    """Every tick's wrench: the loop produces one per tick, the node consumes."""

    def __init__(self, buffer: memoryview | bytearray, capacity: int = HISTORY_CAPACITY) -> None:
        super().__init__(buffer, capacity, "WrenchHistoryRing")

    @classmethod
    def nbytes(cls, capacity: int = HISTORY_CAPACITY, record_words: int = RECORD_WORDS) -> int:
        return SpscRing.nbytes(capacity, record_words)

    def drain(self) -> list[tuple[int, np.ndarray]]:
        """Node side: every record, oldest first (copies), the ring left empty."""
        out = []
        while (slot := self.peek()) >= 0:
            out.append((int(self.record_ints[slot, STAMP_WORD]),
                        self.records[slot, WRENCH_WORDS].copy()))
            self.release()
        return out


@dataclass(frozen=True)
class StampedWrench:
    stamp_ns: int
    """Wall clock of the loop tick, ns (the header stamp)."""
    wrench_base: np.ndarray
    """(6,) force [N], torque [N·m] in the base frame."""


class WrenchGapFill:
    """Which wrenches a publication sends: the latest, preceded by one per `period_ns` from the
    drained history for any stretch since the last one sent that is longer than a period."""

    def __init__(self, period_ns: int) -> None:
        if period_ns <= 0:
            raise ConfigError(f"wrench publication period must be > 0 ns, got {period_ns}")
        self.period_ns = period_ns
        self.last_sent_ns: int | None = None
        self.filled = 0
        """Wrenches sent from the history (the node was late), in total."""

    def take(self, history: Iterable[tuple[int, np.ndarray]], latest: StampedWrench,
             ) -> list[StampedWrench]:
        """What to publish now, oldest first. `history`: what the ring held (oldest first);
        `latest`: the loop's latest state, read after draining. Nothing older than or as old as
        the last wrench sent goes out again."""
        out: list[StampedWrench] = []
        last = self.last_sent_ns
        if last is not None:
            for stamp_ns, wrench in history:
                if last + self.period_ns <= stamp_ns <= latest.stamp_ns - self.period_ns:
                    out.append(StampedWrench(stamp_ns, wrench))
                    last = stamp_ns
        self.filled += len(out)
        if last is None or latest.stamp_ns > last:
            out.append(latest)
            last = latest.stamp_ns
        self.last_sent_ns = last
        return out
