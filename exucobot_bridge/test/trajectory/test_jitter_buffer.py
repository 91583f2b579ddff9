from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.jitter_buffer import InsertResult, JitterBuffer
from exucobot_bridge.trajectory.reference_sample import ReferenceSample


def _s(seq: int) -> ReferenceSample:
    return ReferenceSample(seq, seq * 0.01, 0.01, 0, (0.4, 0.0, 0.4))


def test_samples_come_out_ordered_by_sequence_whatever_the_arrival_order():
    buffer = JitterBuffer(8)
    for seq in (3, 1, 2, 5, 4):
        assert buffer.insert(_s(seq)) is InsertResult.ACCEPTED
    assert [buffer.pop().sequence for _ in range(5)] == [1, 2, 3, 4, 5]
    assert buffer.pop() is None


def test_duplicates_and_late_samples_are_dropped_and_counted():
    buffer = JitterBuffer(8)
    buffer.insert(_s(1))
    buffer.insert(_s(2))
    assert buffer.insert(_s(2)) is InsertResult.DUPLICATE
    assert buffer.pop().sequence == 1
    assert buffer.insert(_s(1)) is InsertResult.DUPLICATE  # just played
    buffer.pop()
    assert buffer.insert(_s(1)) is InsertResult.LATE
    assert (buffer.duplicates, buffer.late, len(buffer)) == (2, 1, 0)


def test_overflow_drops_the_oldest_and_counts_it():
    buffer = JitterBuffer(3)
    for seq in range(1, 4):
        buffer.insert(_s(seq))
    assert buffer.insert(_s(4)) is InsertResult.ACCEPTED_DROPPED_OLDEST
    assert buffer.dropped_overflow == 1
    assert [buffer.pop().sequence for _ in range(3)] == [2, 3, 4]


def test_capacity_below_one_is_a_config_error():
    with pytest.raises(ConfigError, match="capacity must be >= 1"):
        JitterBuffer(0)


@given(st.lists(st.integers(0, 40), max_size=100), st.integers(1, 10))
def test_any_arrival_pattern_keeps_the_buffer_sorted_unique_and_bounded(sequences, capacity):
    buffer = JitterBuffer(capacity)
    played: list[int] = []
    for i, seq in enumerate(sequences):
        buffer.insert(_s(seq))
        assert len(buffer) <= capacity
        if i % 3 == 2 and (s := buffer.pop()) is not None:
            played.append(s.sequence)
    while (s := buffer.pop()) is not None:
        played.append(s.sequence)
    assert played == sorted(set(played))
