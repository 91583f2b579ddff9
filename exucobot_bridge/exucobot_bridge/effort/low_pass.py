"""First-order low-pass filter for irregularly sampled vectors (time passed in)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


class FirstOrderLowPass:
    """y += alpha * (x - y) with alpha = 1 - exp(-2π f_c Δt), Δt from the sample stamps.

    The exact discretisation of ``τ dy/dt = x - y`` (τ = 1 / (2π f_c)) for a sample-and-hold
    input, so irregular sample intervals are handled. The first sample passes through unchanged.
    A convex combination of its inputs, so it never leaves a ball that contains all inputs (a
    clamp before the filter stays valid after it).
    """

    def __init__(self, cutoff_hz: float) -> None:
        self._time_constant_s = 1.0 / (2.0 * math.pi * cutoff_hz)
        self._state: NDArray[np.float64] | None = None
        self._last_stamp_ns: int | None = None

    def reset(self) -> None:
        self._state = None
        self._last_stamp_ns = None

    def update(self, value: ArrayLike, stamp_ns: int) -> NDArray[np.float64]:
        x = np.array(value, dtype=float)
        if self._state is None or self._last_stamp_ns is None:
            self._state = x
        else:
            dt_s = max(stamp_ns - self._last_stamp_ns, 0) * 1e-9
            alpha = 1.0 - math.exp(-dt_s / self._time_constant_s)
            self._state = self._state + alpha * (x - self._state)
        self._last_stamp_ns = stamp_ns
        return self._state.copy()
