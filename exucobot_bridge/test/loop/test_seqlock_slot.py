"""SeqlockSlot readers: a reader the writer overtakes (descheduled, slow) keeps reading, however
long that takes; only a write that stays in progress is an error. Time is faked: each look at
the clock advances it 10 ms, as for a reader that the machine's load keeps off the CPU."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from exucobot_bridge.shared_memory import seqlock_slot
from exucobot_bridge.shared_memory.seqlock_slot import SeqlockSlot, SlotReadError


@pytest.fixture
def slow_clock(monkeypatch):
    ticks = itertools.count()
    monkeypatch.setattr(seqlock_slot.time, "monotonic", lambda: next(ticks) * 0.010)
    monkeypatch.setattr(seqlock_slot.time, "sleep", lambda _s: None)


class OvertakingRecord:
    """The slot's record, with a writer completing `writes` further writes during the first
    copies a reader makes."""

    def __init__(self, slot: SeqlockSlot, writes: int) -> None:
        self.slot, self.record, self.writes = slot, slot.record, writes

    def __getitem__(self, index: slice) -> np.ndarray:
        if self.writes:
            self.writes -= 1
            self.slot.begin_write()
            self.record += 1.0
            self.slot.end_write()
        return self.record[index]


def test_a_reader_overtaken_for_longer_than_the_timeout_still_gets_a_complete_record(slow_clock):
    slot = SeqlockSlot(bytearray(SeqlockSlot.nbytes(4)), 4)
    slot.write(np.zeros(4))
    slot.record = OvertakingRecord(slot, writes=20)  # type: ignore[assignment]
    out = np.empty(4)
    version = slot.read_into(out, timeout_s=0.05)
    assert version == 21
    assert np.array_equal(out, np.full(4, 20.0))  # the last complete write, not a torn one


def test_a_writer_stopped_mid_write_is_reported_after_the_timeout(slow_clock):
    slot = SeqlockSlot(bytearray(SeqlockSlot.nbytes(4)), 4)
    slot.write(np.zeros(4))
    slot.begin_write()  # and never end_write
    with pytest.raises(SlotReadError, match=r"mid-write for 50 ms \(sequence 3\): its writer "
                                            "stopped mid-write"):
        slot.read_into(np.empty(4), timeout_s=0.05)


def test_a_never_written_slot_reads_as_version_0():
    slot = SeqlockSlot(bytearray(SeqlockSlot.nbytes(2)), 2)
    out = np.ones(2)
    assert slot.read_into(out) == 0
    assert np.array_equal(out, np.zeros(2))
