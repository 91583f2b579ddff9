"""loop/tick_history.py: every tick kept for the node, and the fill that sends one tick per
period for the time a late timer or a starved node missed, at each topic's own rate."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.tick_history import PeriodFill, TickBacklog, TickHistoryRing

MS = 1_000_000
PERIOD = 4 * MS  # 250 Hz


def tick(t_ns: int, wall_ns: int | None = None) -> np.ndarray:
    """A tick record at robot time `t_ns`, stamped `wall_ns` (default the same); its wrench's
    fx is the robot time in ms (to tell ticks apart)."""
    words = np.zeros(L.TICK_WORDS)
    words.view(np.int64)[L.S_ROBOT_TIME_NS] = t_ns
    words.view(np.int64)[L.S_WALL_TIME_NS] = t_ns if wall_ns is None else wall_ns
    words[L.S_WRENCH] = t_ns / MS
    return words


def new_ring(capacity: int = 2048) -> TickHistoryRing:
    return TickHistoryRing(bytearray(TickHistoryRing.nbytes_for(L.TICK_WORDS, capacity)),
                           L.TICK_WORDS, capacity)


def loop_ticks(ring: TickHistoryRing, start_ms: int, end_ms: int, jitter_ns: int = 0) -> None:
    """The loop's pushes, one per robot ms; odd ticks stamped `jitter_ns` late on the wall
    clock (a loop catching up after a late tick: two stamps a few microseconds apart)."""
    for t in range(start_ms, end_ms):
        assert ring.push(tick(t * MS, t * MS + (jitter_ns if t % 2 else 0)))


def publish(fill: PeriodFill, ring: TickHistoryRing) -> list[int]:
    """A publication: drain into the backlog, then the latest state (the ring's last tick); the
    stamps sent, ms."""
    drained = ring.drain()
    fill.backlog.add(drained)
    latest = drained[-1] if len(drained) else fill.backlog.rows[-1]
    return [int(words.view(np.int64)[L.S_ROBOT_TIME_NS]) // MS
            for words in fill.take(latest.copy())]


def stamps_ms(words: list[np.ndarray]) -> list[float]:
    return [int(w.view(np.int64)[L.S_ROBOT_TIME_NS]) / MS for w in words]


def backlog() -> TickBacklog:
    return TickBacklog(L.TICK_WORDS, L.S_ROBOT_TIME_NS)


def test_on_time_publications_send_only_the_latest_tick() -> None:
    ring, fill = new_ring(), backlog().fill(PERIOD)
    sent = []
    for k in range(1, 50):
        loop_ticks(ring, (k - 1) * 4, k * 4)
        sent += publish(fill, ring)
    assert sent == [k * 4 - 1 for k in range(1, 50)]
    assert fill.filled == 0


def test_a_starved_node_fills_its_gap_with_one_tick_per_period_oldest_first() -> None:
    ring, fill = new_ring(), backlog().fill(PERIOD)
    loop_ticks(ring, 0, 4)
    first = publish(fill, ring)
    loop_ticks(ring, 4, 304)  # 300 ms without a publication
    burst = publish(fill, ring)
    stamps = first + burst
    assert stamps[0] == 3 and stamps[-1] == 303
    assert np.all(np.diff(stamps) >= 4) and max(np.diff(stamps)) == 4  # no gap, no crowding
    assert fill.filled == len(burst) - 1 == 74


def test_a_1khz_topic_behind_a_slow_timer_still_sends_every_tick_once() -> None:
    """An rclpy timer asked for 1 kHz fires at a few hundred Hz: what it missed goes out with
    the next call, each tick once, in order, also when the loop caught up after late ticks
    (wall stamps 0.95 ms late on every other tick: 50 µs before the next one)."""
    ring, fill = new_ring(), backlog().fill(1 * MS)
    sent: list[int] = []
    t = 0
    for step in (1, 3, 1, 2, 5, 1, 1, 4, 2, 1) * 20:  # timer calls 1-5 ms apart
        loop_ticks(ring, t, t + step, jitter_ns=950_000)
        t += step
        sent += publish(fill, ring)
    assert sent == list(range(t))
    assert fill.filled == t - 200


def test_every_topic_at_its_own_rate_from_one_backlog() -> None:
    shared = backlog()
    pose, joints = shared.fill(1 * MS), shared.fill(20 * MS)
    ring = new_ring()
    sent: dict[str, list[int]] = {"pose": [], "joints": []}
    for k, t in enumerate(range(0, 420, 7)):  # the pose timer every 7 ms, the joints' 42
        loop_ticks(ring, t, t + 7)
        sent["pose"] += publish(pose, ring)
        if k % 6 == 0:
            sent["joints"] += publish(joints, ring)
        assert len(shared.rows) <= 43  # what no publisher needs any more is dropped
    assert sent["pose"] == list(range(6, 420))  # from the first call on, each tick once
    assert set(np.diff(sent["joints"])) == {20, 22}  # 42 ms: the latest and one between


def test_nothing_is_sent_twice() -> None:
    fill = backlog().fill(PERIOD)
    assert stamps_ms(fill.take(tick(10 * MS))) == [10]
    assert fill.take(tick(10 * MS)) == []  # the same state again
    fill.backlog.add(np.array([tick(10 * MS), tick(11 * MS)]))
    assert stamps_ms(fill.take(tick(11 * MS))) == [11]  # the latest, newer: the timer's call
    assert fill.take(tick(11 * MS)) == []


def test_a_full_ring_refuses_and_counts_and_keeps_the_oldest() -> None:
    ring = new_ring(capacity=16)
    for t in range(20):
        ring.push(tick(t * MS))
    assert ring.dropped_full == 4 and len(ring) == 16
    assert stamps_ms(list(ring.drain())) == list(range(16)) and len(ring) == 0
    assert ring.drain().shape == (0, L.TICK_WORDS)


def test_a_non_positive_period_is_refused_by_name() -> None:
    with pytest.raises(ConfigError, match="publication period must be > 0 ns"):
        backlog().fill(0)


def test_a_robot_clock_that_begins_again_starts_a_new_stream_of_ticks() -> None:
    """A new connection counts the robot's time from its start again: the ticks after it go
    out, the fill does not wait for the old clock to be passed."""
    ring, fill = new_ring(), backlog().fill(1 * MS)
    loop_ticks(ring, 1000, 1010)
    assert publish(fill, ring) == [1009]
    loop_ticks(ring, 0, 5)
    assert publish(fill, ring) == [4]
    loop_ticks(ring, 5, 8)
    assert publish(fill, ring) == [5, 6, 7]
