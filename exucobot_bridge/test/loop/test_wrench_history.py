"""loop/wrench_history.py: every tick's wrench kept for the node, and the gap fill that sends
one per period for the time a starved node missed."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.wrench_history import (
    StampedWrench,
    WrenchGapFill,
    WrenchHistoryRing,
)

MS = 1_000_000
PERIOD = 4 * MS  # 250 Hz


def wrench(fx: float) -> np.ndarray:
    return np.array([fx, 0.0, 0.0, 0.0, 0.0, 0.0])


def loop_ticks(ring: WrenchHistoryRing, start_ms: int, end_ms: int) -> None:
    """The loop's pushes, one per ms; the force is the tick's time in ms (to tell them apart)."""
    for t in range(start_ms, end_ms):
        assert ring.push(t * MS, wrench(float(t)))


def publish(fill: WrenchGapFill, ring: WrenchHistoryRing, now_ms: int) -> list[StampedWrench]:
    """The node's publication at `now_ms`: drain, then the latest state (the last tick)."""
    history = ring.drain()
    return fill.take(history, StampedWrench((now_ms - 1) * MS, wrench(float(now_ms - 1))))


def test_on_time_publications_send_only_the_latest_wrench() -> None:
    ring, fill = WrenchHistoryRing(bytearray(WrenchHistoryRing.nbytes())), WrenchGapFill(PERIOD)
    sent = []
    for k in range(1, 50):
        loop_ticks(ring, (k - 1) * 4, k * 4)
        sent += publish(fill, ring, k * 4)
    assert [w.stamp_ns // MS for w in sent] == [k * 4 - 1 for k in range(1, 50)]
    assert fill.filled == 0


def test_a_starved_node_fills_its_gap_with_one_wrench_per_period_oldest_first() -> None:
    ring, fill = WrenchHistoryRing(bytearray(WrenchHistoryRing.nbytes())), WrenchGapFill(PERIOD)
    loop_ticks(ring, 0, 4)
    first = publish(fill, ring, 4)
    loop_ticks(ring, 4, 304)  # 300 ms without a publication
    burst = publish(fill, ring, 304)
    stamps = [w.stamp_ns // MS for w in first + burst]
    assert stamps[0] == 3 and stamps[-1] == 303
    assert np.all(np.diff(stamps) >= 4) and max(np.diff(stamps)) == 4  # no gap, no crowding
    assert [w.wrench_base[0] for w in burst] == [float(t) for t in stamps[1:]]  # each its own
    assert fill.filled == len(burst) - 1 == 74


def test_nothing_is_sent_twice_or_backwards() -> None:
    fill = WrenchGapFill(PERIOD)
    latest = StampedWrench(10 * MS, wrench(1.0))
    assert fill.take([], latest) == [latest]
    assert fill.take([(10 * MS, wrench(1.0))], latest) == []  # the same state again
    assert fill.take([(8 * MS, wrench(2.0))], StampedWrench(9 * MS, wrench(2.0))) == []


def test_a_full_ring_refuses_and_counts_and_the_fill_starts_where_records_are() -> None:
    ring = WrenchHistoryRing(bytearray(WrenchHistoryRing.nbytes(capacity=16)), capacity=16)
    for t in range(20):
        ring.push(t * MS, wrench(float(t)))
    assert ring.dropped_full == 4 and len(ring) == 16
    assert [t // MS for t, _ in ring.drain()] == list(range(16)) and len(ring) == 0


def test_a_non_positive_period_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="wrench publication period must be > 0 ns"):
        WrenchGapFill(0)
