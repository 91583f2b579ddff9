"""Every tick of the loop kept for the node, so the bridge's state topics carry one tick per
period at the rate each is configured for, also when the node's timer was late or the node
was starved.

The node publishes `/franka/ee_pose`, `/franka/joint_states`, `/franka/external_wrench` and
`/franka/commanded_twist` from timers at their configured rates (up to the loop's 1 kHz), each
from the loop's latest state: the freshest value, no added delay. An rclpy timer asked for
1 kHz is not served at 1 kHz (about 780 Hz for the bridge alone on the 2-core machine, a few
hundred Hz in a session), and a starved node publishes nothing for the time it gets no CPU: a
short push could vanish from the wrench topic, mbs_sim's input and the recording.

So the loop also pushes the leading words of each tick's state record (`loop_layout.TICK_DTYPE`:
stamps, joints, pose, wrench, twist) into a `TickHistoryRing`. At each publication the node
drains the ring into a `TickBacklog`, and the publisher's `PeriodFill` picks from it one tick
per period for any stretch since the last tick it sent, oldest first, before the latest state.
In steady state on time it picks none: the stream is the latest state at each timer call.
Which ticks are a period apart is judged on the robot's clock (each tick 1 ms, exactly): the
wall-clock stamps of a loop that caught up after a late tick can be a few microseconds apart,
and a 1 kHz topic must carry both ticks all the same.

`TickHistoryRing` holds HISTORY_CAPACITY ticks (2 s at 1 kHz); a node starved for longer loses
the newest part of the gap (the ring refuses new records when full, counted in
`dropped_full`), and the fill starts where the ring has records again.
"""

from __future__ import annotations

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.shared_memory.spsc_ring import SpscRing

HISTORY_CAPACITY = 2048
LOOP_TICK_NS = 1_000_000
"""The robot's control period, ns: ticks closer than half of it to a period's boundary count as
on it."""


class TickHistoryRing(SpscRing):
    """Loop → node SPSC ring of tick records (`record_words` float64 words each; the int64
    words, such as the stamps, are read through an int64 view of the same words)."""

    def __init__(self, buffer: memoryview | bytearray, record_words: int,
                 capacity: int = HISTORY_CAPACITY) -> None:
        super().__init__(buffer, capacity, record_words, "TickHistoryRing")

    @classmethod
    def nbytes_for(cls, record_words: int, capacity: int = HISTORY_CAPACITY) -> int:
        return SpscRing.nbytes(capacity, record_words)

    def push(self, words: np.ndarray) -> bool:
        """Loop side, every tick: append a copy of `words`; False (and counted) if full."""
        slot = self.reserve()
        if slot < 0:
            return False
        self.records[slot] = words
        self.commit()
        return True

    def drain(self) -> np.ndarray:
        """Node side: every record, oldest first, as an (n, record_words) copy; the ring left
        empty."""
        return self.take_all()


class TickBacklog:
    """The drained ticks the node's publishers may still send, oldest first: what is older
    than every publisher's last sent tick is dropped at each `add`."""

    def __init__(self, record_words: int, time_word: int,
                 capacity: int = HISTORY_CAPACITY) -> None:
        """time_word: the int64 word of a record that orders the ticks, ns (the robot's clock)."""
        self.time_word = time_word
        self.capacity = capacity
        self.rows = np.zeros((0, record_words))
        self.fills: list[PeriodFill] = []

    def times_ns(self) -> np.ndarray:
        return self.rows.view(np.int64)[:, self.time_word]

    def add(self, rows: np.ndarray) -> None:
        sent = [f.last_sent_ns for f in self.fills]
        keep = self.rows
        if len(rows) and len(keep) and rows.view(np.int64)[0, self.time_word] \
                < keep.view(np.int64)[-1, self.time_word]:
            keep = keep[:0]  # the robot's clock began again: the old ticks are another stream
        if sent and None not in sent:
            oldest_needed = min(s for s in sent if s is not None)
            keep = keep[np.searchsorted(self.times_ns(), oldest_needed, side="right"):]
        if len(rows):
            keep = np.concatenate((keep, rows))
        self.rows = keep[-self.capacity:]

    def fill(self, period_ns: int) -> PeriodFill:
        """A publisher's fill over this backlog, one tick per `period_ns`."""
        fill = PeriodFill(self, period_ns)
        self.fills.append(fill)
        return fill


class PeriodFill:
    """Which ticks a publication sends: the latest state, preceded by one tick per period from
    the backlog for any stretch since the last one sent that is longer than a period. Ticks
    within half a loop tick of a period count as a period apart (`LOOP_TICK_NS`)."""

    def __init__(self, backlog: TickBacklog, period_ns: int) -> None:
        if period_ns <= 0:
            raise ConfigError(f"publication period must be > 0 ns, got {period_ns}")
        self.backlog = backlog
        self.period_ns = period_ns
        self.tolerance_ns = min(LOOP_TICK_NS, period_ns) // 2
        self.last_sent_ns: int | None = None
        """The robot time of the last tick sent, ns (the backlog's time word)."""
        self.filled = 0
        """Ticks sent from the backlog (the publication was late), in total."""

    def take(self, latest: np.ndarray) -> list[np.ndarray]:
        """What to publish now, oldest first: rows of the backlog, then `latest` (the loop's
        latest state's tick words, read after the backlog's last `add`). Nothing as old as or
        older than the last tick sent goes out again, unless the robot's clock began again."""
        latest_ns = int(latest.view(np.int64)[self.backlog.time_word])
        out: list[np.ndarray] = []
        last = self.last_sent_ns
        if last is not None and latest_ns < last:  # the robot's clock began again (a new
            last = None                            # connection): a new stream of ticks
        if last is not None:
            times = self.backlog.times_ns()
            first = int(np.searchsorted(times, last + self.period_ns - self.tolerance_ns))
            end = int(np.searchsorted(times, latest_ns - self.period_ns + self.tolerance_ns,
                                      side="right"))
            for i in range(first, end):
                time_ns = int(times[i])
                if time_ns > last and time_ns >= last + self.period_ns - self.tolerance_ns:
                    out.append(self.backlog.rows[i])
                    last = time_ns
        self.filled += len(out)
        if last is None or latest_ns > last:
            out.append(latest)
            last = latest_ns
        self.last_sent_ns = last
        return out
