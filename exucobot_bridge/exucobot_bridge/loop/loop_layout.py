"""Word layout of the shared memory between the franka_bridge node and its loop process.

One `LoopChannels` object maps a single shared-memory block into the regions both sides use:
the reference SampleRing (node → loop), the UserWrenchRing (node → loop), the
TickHistoryRing (loop → node: every tick's leading state words, for publication at the configured
rates without gaps; loop/tick_history.py), the command slot
(node → loop), the state slot (loop → node, rewritten every tick), the text slot and the
loop-period histogram (loop → node, counters).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from exucobot_bridge.loop.tick_history import TickHistoryRing
from exucobot_bridge.loop.user_wrench_playout import UserWrenchRing
from exucobot_bridge.shared_memory.seqlock_slot import SeqlockSlot
from exucobot_bridge.trajectory.sample_ring import SampleRing
from exucobot_bridge.trajectory.streamer_config import StreamerState

# --- state slot (loop -> node) -----------------------------------------------------------------
_I, _F = np.int64, np.float64
STATE_DTYPE = np.dtype([
    ("tick", _I), ("robot_time_ns", _I), ("wall_time_ns", _I),
    ("q_rad", _F, (7,)), ("dq_rad_s", _F, (7,)), ("position_base_m", _F, (3,)),
    ("orientation_base_xyzw", _F, (4,)),
    ("wrench_base", _F, (6,)),  # the published wrench: O_F_ext_hat_K less the EE inertia
    ("twist_base", _F, (6,)),  # the command of the tick, m/s and rad/s
    ("reference_position_base_m", _F, (3,)),
    ("streamer_state", _I),  # index into STATE_NAMES
    ("fill", _I), ("target_fill", _I), ("underruns", _I), ("late", _I), ("duplicates", _I),
    ("dropped", _I), ("rejected", _I), ("drift_m", _F), ("clamps", _I), ("skew_factor", _F),
    ("mode", _I),  # index into ROBOT_MODES
    ("success_rate", _F), ("errors", _I), ("overruns", _I),
    ("period_last_s", _F), ("period_max_s", _F), ("running", _I), ("ring_dropped", _I),
    ("reference_sequence", _I),
    ("finished", _I),  # 1 once the loop ended the motion (ramp to rest, then motion_finished)
    ("gaps", _I),  # loop periods >= GAP_S: the robot aborts after 20 lost packets (20 ms)
    ("missed_ticks", _I),  # robot ticks the loop did not see (robot clock steps > 1 ms, summed)
    ("robot_step_max_ns", _I),  # largest robot-clock step between two loop ticks, ns
    ("skipped", _I),  # samples skipped by the streamer's lag recovery
    # over-limit episodes (StreamerStats): how many are over, their time off the reference in
    # all (s) and the farthest (m); the last one's duration (s) and largest offset (m)
    ("episodes", _I), ("time_off_s", _F), ("farthest_m", _F), ("episode_s", _F),
    ("episode_max_m", _F),
])
"""The state slot's one layout: 8-byte words, integers and floats by name. The node reads it by
name (`state_fields`); the loop writes it every tick through the word indices below, derived
from this dtype (a float64 view and an int64 view of the words: a structured field write costs
several times an index write, at 1 kHz)."""
STATE_WORDS = STATE_DTYPE.itemsize // 8
GAP_S = 0.020
TICK_FIELDS = ("tick", "robot_time_ns", "wall_time_ns", "q_rad", "dq_rad_s", "position_base_m",
               "orientation_base_xyzw", "wrench_base", "twist_base")
"""The leading fields of the state record that the loop also keeps for every tick
(TickHistoryRing): what the node's state topics publish."""
TICK_DTYPE = np.dtype([(n, STATE_DTYPE.fields[n][0]) for n in TICK_FIELDS])  # type: ignore[index]
"""A tick record: the first TICK_WORDS words of a state record, by the same names (packed:
the same offsets as there, since TICK_FIELDS lead the state record; test_loop_layout)."""
TICK_WORDS = TICK_DTYPE.itemsize // 8


def _word(name: str) -> int:
    return int(STATE_DTYPE.fields[name][1]) // 8  # type: ignore[index]


S_TICK, S_ROBOT_TIME_NS, S_WALL_TIME_NS = (_word(n) for n in (
    "tick", "robot_time_ns", "wall_time_ns"))
S_Q, S_DQ, S_POS, S_QUAT, S_WRENCH, S_TWIST, S_REF_POS = (_word(n) for n in (
    "q_rad", "dq_rad_s", "position_base_m", "orientation_base_xyzw", "wrench_base",
    "twist_base", "reference_position_base_m"))
S_STATE, S_FILL, S_TARGET, S_UNDERRUNS, S_LATE, S_DUPLICATES, S_DROPPED, S_REJECTED = (
    _word(n) for n in ("streamer_state", "fill", "target_fill", "underruns", "late",
                       "duplicates", "dropped", "rejected"))
S_DRIFT, S_CLAMPS, S_SKEW, S_MODE, S_SUCCESS, S_ERRORS, S_OVERRUNS = (_word(n) for n in (
    "drift_m", "clamps", "skew_factor", "mode", "success_rate", "errors", "overruns"))
S_PERIOD_LAST, S_PERIOD_MAX, S_RUNNING, S_RING_DROPPED, S_REF_SEQUENCE = (_word(n) for n in (
    "period_last_s", "period_max_s", "running", "ring_dropped", "reference_sequence"))
S_FINISHED, S_GAPS, S_MISSED_TICKS, S_ROBOT_STEP_MAX_NS, S_SKIPPED = (_word(n) for n in (
    "finished", "gaps", "missed_ticks", "robot_step_max_ns", "skipped"))
S_EPISODES, S_TIME_OFF_S, S_FARTHEST_M, S_EPISODE_S, S_EPISODE_MAX_M = (_word(n) for n in (
    "episodes", "time_off_s", "farthest_m", "episode_s", "episode_max_m"))
INT_WORDS = tuple(_word(n) for n in STATE_DTYPE.names or ()
                  if STATE_DTYPE.fields[n][0].kind == "i")  # type: ignore[index]


def state_fields(words: np.ndarray) -> np.void:
    """The state record `words` (STATE_WORDS float64 words) by name: a structured view of the
    same memory (fields are views too; `int(...)`/`float(...)` or `.copy()` to keep a value)."""
    if words.dtype != np.float64 or words.shape != (STATE_WORDS,):
        raise ValueError(f"a state record is {STATE_WORDS} float64 words, got "
                         f"{words.dtype} {words.shape}")
    return cast("np.void", words.view(STATE_DTYPE)[0])


def tick_fields(words: np.ndarray) -> np.void:
    """A tick record (TICK_WORDS float64 words, or a whole state record's leading words) by
    name, like `state_fields`."""
    if words.dtype != np.float64 or words.shape[-1:] != (TICK_WORDS,) or words.ndim != 1:
        raise ValueError(f"a tick record is {TICK_WORDS} float64 words, got "
                         f"{words.dtype} {words.shape}")
    return cast("np.void", np.ascontiguousarray(words).view(TICK_DTYPE)[0])


# --- command slot (node -> loop) --------------------------------------------------------------
COMMAND_DTYPE = np.dtype([("stop", _F), ("recover", _F), ("resync", _F),  # request counters
                          ("spare", _F, (5,))])
"""The command slot: each request is a counter the node increments and the loop acts on when it
changes."""
COMMAND_WORDS = COMMAND_DTYPE.itemsize // 8
C_STOP, C_RECOVER, C_RESYNC = (int(COMMAND_DTYPE.fields[n][1]) // 8  # type: ignore[index]
                               for n in ("stop", "recover", "resync"))

# --- text slot (loop -> node): last robot error, last rejection reason, UTF-8, NUL padded -------
TEXT_BYTES = 256
TEXT_FIELDS = ("last_error", "last_reject_reason")

# --- loop period histogram (loop -> node) ---------------------------------------------------
HIST_BIN_S = 10e-6
HIST_BINS = 2000  # 0 .. 20 ms; the last bin collects everything longer

STATE_NAMES = tuple(s.name for s in StreamerState)
ROBOT_MODES = ("idle", "move", "reflex", "user_stopped", "tracking_error", "other")
"""The robot's mode, or the loop's own `tracking_error` while it holds the robot stopped after
the tracking watchdog fired (loop/tracking_watchdog.py): a stop like a reflex, for mbs_sim."""
STOPPED_MODES = ("reflex", "tracking_error")
"""Modes in which the robot is held stopped until a recovery (mbs_sim pauses in them)."""
RING_CAPACITY = 64


def mode_code(mode: str) -> int:
    return ROBOT_MODES.index(mode) if mode in ROBOT_MODES else len(ROBOT_MODES) - 1


@dataclass(frozen=True)
class Regions:
    ring: int
    user_wrench: int
    tick_history: int
    command: int
    state: int
    text: int
    hist: int
    total: int


def regions() -> Regions:
    def up(n: int) -> int:
        return (n + 63) // 64 * 64

    ring = 0
    user_wrench = ring + up(SampleRing.nbytes(RING_CAPACITY))
    tick_history = user_wrench + up(UserWrenchRing.nbytes())
    command = tick_history + up(TickHistoryRing.nbytes_for(TICK_WORDS))
    state = command + up(SeqlockSlot.nbytes(COMMAND_WORDS))
    text = state + up(SeqlockSlot.nbytes(STATE_WORDS))
    hist = text + up(SeqlockSlot.nbytes(TEXT_BYTES * len(TEXT_FIELDS) // 8))
    return Regions(ring, user_wrench, tick_history, command, state, text, hist,
                   hist + 8 * HIST_BINS)


class LoopChannels:
    """Views of one shared buffer (zero-filled at creation); create one per process."""

    def __init__(self, buffer: memoryview) -> None:
        r = regions()
        if len(buffer) < r.total:
            raise ValueError(f"loop shared memory has {len(buffer)} bytes, needs {r.total}")
        self._slices = [buffer[a:b] for a, b in (
            (r.ring, r.user_wrench), (r.user_wrench, r.tick_history),
            (r.tick_history, r.command), (r.command, r.state),
            (r.state, r.text), (r.text, r.hist), (r.hist, r.total))]
        ring, user_wrench, tick_history, command, state, text, hist = self._slices
        self.ring = SampleRing(ring, RING_CAPACITY)
        self.user_wrench = UserWrenchRing(user_wrench)
        self.tick_history = TickHistoryRing(tick_history, TICK_WORDS)
        self.command = SeqlockSlot(command, COMMAND_WORDS)
        self.state = SeqlockSlot(state, STATE_WORDS)
        self.text = SeqlockSlot(text, TEXT_BYTES * len(TEXT_FIELDS) // 8)
        self.period_histogram = np.ndarray((HIST_BINS,), dtype=np.int64, buffer=hist)

    def release(self) -> None:
        """Drop this object's arrays and release its views of the buffer, so that the shared
        memory can be unmapped; the channels are unusable afterwards. (NumPy arrays keep no
        export of the buffer: an array taken from these channels must not be used after the
        segment is closed.)"""
        for name in ("ring", "user_wrench", "tick_history", "command", "state", "text",
                     "period_histogram"):
            self.__dict__.pop(name, None)
        for view in self._slices:
            view.release()
        self._slices = []

    def write_text(self, **fields: str) -> None:
        """Loop side, rare (on change): replace the named text fields."""
        current = self.read_text()
        current.update(fields)
        raw = bytearray(TEXT_BYTES * len(TEXT_FIELDS))
        for i, name in enumerate(TEXT_FIELDS):
            data = current[name].encode()[: TEXT_BYTES - 1]
            raw[i * TEXT_BYTES: i * TEXT_BYTES + len(data)] = data
        self.text.write(np.frombuffer(bytes(raw), dtype=np.float64))

    def read_text(self) -> dict[str, str]:
        out = np.zeros(self.text.words, dtype=np.float64)
        self.text.read_into(out)
        raw = out.tobytes()
        return {name: raw[i * TEXT_BYTES:(i + 1) * TEXT_BYTES].split(b"\0", 1)[0].decode(
            errors="replace") for i, name in enumerate(TEXT_FIELDS)}
