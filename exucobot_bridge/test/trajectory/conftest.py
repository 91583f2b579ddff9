"""Shared helpers of the trajectory tests: a reference sinusoid and a streamer driver."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

import numpy as np
import pytest

from exucobot_bridge.trajectory.reference_sample import ReferenceSample

CENTER_BASE_M = (0.4, 0.0, 0.4)


class Sinusoid:
    """p(t) = center + amplitude·sin(ωt)·direction, with exact derivatives."""

    def __init__(
        self,
        amplitude_m: float = 0.1,
        frequency_hz: float = 1.0,
        direction: tuple[float, float, float] = (1.0, 0.0, 0.0),
    ) -> None:
        self.amplitude_m = amplitude_m
        self.omega = 2.0 * math.pi * frequency_hz
        self.direction = direction

    def state(self, t_s: float) -> list[float]:
        """[p(3), v(3), a(3)] at `t_s`."""
        a, w, d = self.amplitude_m, self.omega, self.direction
        s, c = math.sin(w * t_s), math.cos(w * t_s)
        return (
            [CENTER_BASE_M[i] + a * s * d[i] for i in range(3)]
            + [a * w * c * d[i] for i in range(3)]
            + [-a * w * w * s * d[i] for i in range(3)]
        )

    def sample(self, sequence: int, period_s: float, stamp_ns: int = 0) -> ReferenceSample:
        """Sample number `sequence` of a stream with one sample every `period_s`."""
        x = self.state(sequence * period_s)
        return ReferenceSample(
            sequence, sequence * period_s, period_s, stamp_ns, tuple(x[0:3]), tuple(x[3:6]),
            tuple(x[6:9]),
        )  # fmt: skip


@pytest.fixture
def sinusoid() -> Sinusoid:
    return Sinusoid()


def run_streamer(
    streamer,
    arrivals: Iterable[tuple[int, ReferenceSample]],
    n_ticks: int,
    tick_ns: int = 1_000_000,
    on_tick: Callable | None = None,
) -> dict[str, np.ndarray]:
    """Drive `streamer` for `n_ticks`; `arrivals` are (arrival_ns, sample), sorted by time.

    Returns arrays: twist (N, 6), position / commanded (N, 3), state names (N,).
    """
    pending = sorted(arrivals, key=lambda x: x[0])
    k = 0
    twists = np.zeros((n_ticks, 6))
    reference = np.zeros((n_ticks, 3))
    commanded = np.zeros((n_ticks, 3))
    states = []
    for i in range(n_ticks):
        now = i * tick_ns
        while k < len(pending) and pending[k][0] <= now:
            streamer.offer(pending[k][1], pending[k][0])
            k += 1
        if on_tick is not None:
            on_tick(i, now, streamer)
        out = streamer.tick(now)
        twists[i] = out.twist_base
        reference[i] = out.position_base_m
        commanded[i] = out.commanded_position_base_m
        states.append(out.state.name)
    return {"twist": twists, "position": reference, "commanded": commanded,
            "state": np.array(states)}  # fmt: skip
