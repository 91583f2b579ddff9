"""The 1 kHz loop with the mock robot allocates nothing it keeps, tick after tick, at rest and
following a moving reference: in simulated time, after a warm-up, the bytes malloc holds
(glibc's `mallinfo2`: NumPy's buffers, Pinocchio's and eigenpy's C++ objects) and the bytes
Python's allocators hold (tracemalloc) end where they started, within a few kB.

Two measures because neither sees everything: a C++ object a binding never frees is invisible
to tracemalloc (eigenpy's `pin.Quaternion(rotation)` leaks its quaternion that way, 80 B a
call), and Python objects live in pymalloc's own arenas, outside malloc's count."""

from __future__ import annotations

import ctypes
import math
import tracemalloc
from collections.abc import Callable

import numpy as np
import pytest

from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.control_loop import ControlLoop
from exucobot_bridge.loop.loop_config import LoopConfig
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.streamer_config import StreamerState

WARM_UP_TICKS = 3000
"""Ticks before the first measure: the streamer fills and plays, caches reach their size."""
NATIVE_TICKS = 10_000
NATIVE_GROWTH_BOUND_B = 16_000
"""Measured 0 B over the 10 000 ticks, both cases; 800 kB with the quaternion leak."""
PYTHON_TICKS = 3000
PYTHON_GROWTH_BOUND_B = 8000
"""Measured under 300 B over the 3000 ticks, both cases; one float kept per tick (a list
appended to) would hold 96 kB."""
SAMPLE_EVERY_TICKS = 5  # the reference at 200 Hz, as mbs_sim sends it
AMPLITUDE_M, FREQUENCY_HZ = 0.03, 0.5


class _MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks",
        "fordblks", "keepcost")]


def _malloc_in_use_function() -> Callable[[], _MallInfo2]:
    try:
        function = ctypes.CDLL(None).mallinfo2
    except AttributeError:
        pytest.skip("the C library has no mallinfo2 (glibc >= 2.33 has)")
    function.restype = _MallInfo2
    return function  # type: ignore[no-any-return]


def malloc_in_use_b(mallinfo2: Callable[[], _MallInfo2]) -> int:
    """Bytes malloc has handed out and not had back: its heaps' chunks and its mmapped ones."""
    info = mallinfo2()
    return int(info.uordblks + info.hblkhd)


class LoopAndReference:
    """The loop in simulated time with a reference at 200 Hz: still, or a sine along x."""

    def __init__(self, moving: bool) -> None:
        config = LoopConfig(backend="mock", realtime=False)
        self.channels = LoopChannels(memoryview(bytearray(L.regions().total)))
        self.loop = ControlLoop(config, MockPanda(config.mock), self.channels)
        self.start_base_m = self.loop.state.position_base_m.copy()
        self.moving = moving
        self.ticks = 0
        self.farthest_m = 0.0
        """Farthest the EE went from its start along x, m."""

    def run(self, ticks: int) -> None:
        omega = 2.0 * math.pi * FREQUENCY_HZ
        for _ in range(ticks):
            if self.ticks % SAMPLE_EVERY_TICKS == 0:
                t_s = (self.ticks + SAMPLE_EVERY_TICKS) * 1e-3
                swing = self.moving * AMPLITUDE_M
                position = self.start_base_m + np.array([swing * math.sin(omega * t_s), 0, 0])
                velocity = np.array([swing * omega * math.cos(omega * t_s), 0.0, 0.0])
                self.channels.ring.push(ReferenceSample.from_arrays(
                    self.ticks // SAMPLE_EVERY_TICKS + 1, t_s, SAMPLE_EVERY_TICKS * 1e-3, 0,
                    position, velocity, np.zeros(3)))
            self.loop.tick()
            offset_m = abs(self.loop.state.position_base_m[0] - self.start_base_m[0])
            self.farthest_m = max(self.farthest_m, float(offset_m))
            if self.ticks % 50 == 0:  # the node drains the tick history at its timers' rates
                self.channels.tick_history.drain()
            self.ticks += 1
        assert self.loop.state.error is None, self.channels.read_text()["last_error"]
        assert self.loop.streamer.state is StreamerState.PLAYING


@pytest.mark.parametrize("moving", [False, True], ids=["at rest", "following a moving reference"])
def test_loop_allocations_stay_flat_after_warm_up(moving: bool) -> None:
    mallinfo2 = _malloc_in_use_function()
    run = LoopAndReference(moving)
    run.run(WARM_UP_TICKS)
    before_b = malloc_in_use_b(mallinfo2)
    run.run(NATIVE_TICKS)
    native_growth_b = malloc_in_use_b(mallinfo2) - before_b
    assert native_growth_b < NATIVE_GROWTH_BOUND_B, (
        f"malloc holds {native_growth_b} B more after {NATIVE_TICKS} ticks "
        f"({native_growth_b / NATIVE_TICKS:.1f} B a tick)")
    tracemalloc.start(1)
    try:
        run.run(100)  # what the first traced ticks allocate and free is not counted twice
        before_b = tracemalloc.get_traced_memory()[0]
        run.run(PYTHON_TICKS)
        python_growth_b = tracemalloc.get_traced_memory()[0] - before_b
        top = tracemalloc.take_snapshot().statistics("lineno")[:3] \
            if python_growth_b >= PYTHON_GROWTH_BOUND_B else []
    finally:
        tracemalloc.stop()
    assert python_growth_b < PYTHON_GROWTH_BOUND_B, (
        f"Python holds {python_growth_b} B more after {PYTHON_TICKS} ticks; most at: "
        + "; ".join(str(stat) for stat in top))
    if moving:  # the arm did follow the sine
        assert run.farthest_m > 0.9 * AMPLITUDE_M
    else:
        assert run.farthest_m < 1e-3
