"""The loop-period part of a status window: statistics of the loop's period histogram between two
status publications, as one frozen value the node copies into StreamerStatus.

The loop counts its periods in a cumulative histogram of `loop_layout.HIST_BIN_S` bins (shared
memory); a window is the difference of two readings. Values are bin centres, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exucobot_bridge.loop import loop_layout as L

STATUS_HIST_BIN_S = 1e-4
"""Bin width of the histogram in the status message (200 bins to 20 ms; the last collects the
rest)."""
OVERRUN_S = 1.5e-3
"""A loop period at least this long counts as an overrun."""


@dataclass(frozen=True)
class LoopPeriodWindow:
    """One status window's loop periods. periods: how many; mean_s, p99_s, max_s: bin centres
    (0.0 when the window has no period); overruns: periods >= OVERRUN_S; histogram: counts per
    `histogram_bin_s` bin."""

    periods: int
    mean_s: float
    p99_s: float
    max_s: float
    overruns: int
    histogram_bin_s: float
    histogram: tuple[int, ...]


def loop_period_window(counts: np.ndarray) -> LoopPeriodWindow:
    """Statistics of one window's histogram counts (L.HIST_BINS,) at L.HIST_BIN_S bins."""
    counts = np.asarray(counts, dtype=np.int64)
    if counts.shape != (L.HIST_BINS,):
        raise ValueError(f"loop period histogram has shape {counts.shape}, expected "
                         f"({L.HIST_BINS},)")
    factor = round(STATUS_HIST_BIN_S / L.HIST_BIN_S)
    coarse = tuple(int(c) for c in counts.reshape(-1, factor).sum(axis=1))
    n = int(counts.sum())
    if n == 0:
        return LoopPeriodWindow(0, 0.0, 0.0, 0.0, 0, STATUS_HIST_BIN_S, coarse)
    centres = (np.arange(L.HIST_BINS) + 0.5) * L.HIST_BIN_S
    cumulative = np.cumsum(counts)
    return LoopPeriodWindow(
        periods=n,
        mean_s=float((counts * centres).sum() / n),
        p99_s=float(centres[np.searchsorted(cumulative, 0.99 * n)]),
        max_s=float(centres[np.nonzero(counts)[0][-1]]),
        overruns=int(counts[int(OVERRUN_S / L.HIST_BIN_S):].sum()),
        histogram_bin_s=STATUS_HIST_BIN_S,
        histogram=coarse)


class LoopPeriodWindows:
    """Turns successive readings of the cumulative histogram into per-window statistics."""

    def __init__(self, first_reading: np.ndarray) -> None:
        self._previous = np.array(first_reading, dtype=np.int64)

    def take(self, reading: np.ndarray) -> LoopPeriodWindow:
        """The window since the previous reading (the constructor's, or the last `take`)."""
        current = np.array(reading, dtype=np.int64)
        window, self._previous = current - self._previous, current
        return loop_period_window(window)
