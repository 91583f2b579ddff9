"""Timing errors of a long-running sender in bounded memory: a histogram, not a list.

effort_replay measures every wrench it sends against its schedule; looping a recording for
hours, a list of them grew without bound (36 MB an hour). `TimingErrors` keeps counts in
`BIN_S` bins over [`LOW_S`, `HIGH_S`) plus the exact extremes: percentiles to within a bin.
"""

from __future__ import annotations

import math

import numpy as np

BIN_S = 1e-5
"""Histogram resolution, s (10 µs)."""
LOW_S, HIGH_S = -0.01, 0.1
"""The histogram's range, s; errors outside it are counted in its first or last bin (the
extremes are kept exactly)."""


class TimingErrors:
    """Signed timing errors (s: late > 0), counted into a fixed histogram."""

    def __init__(self) -> None:
        self._counts = np.zeros(round((HIGH_S - LOW_S) / BIN_S), dtype=np.int64)
        self.count = 0
        self.largest_s = -math.inf

    def add(self, error_s: float) -> None:
        i = int((error_s - LOW_S) / BIN_S)
        self._counts[min(max(i, 0), len(self._counts) - 1)] += 1
        self.count += 1
        if error_s > self.largest_s:
            self.largest_s = error_s

    def percentile_s(self, q: float) -> float:
        """The q-th percentile (0-100), s, to within a bin (a bin's centre); NaN if empty."""
        if self.count == 0:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * self.count))
        i = int(np.searchsorted(np.cumsum(self._counts), rank))
        if rank == self.count or i == len(self._counts) - 1:
            return self.largest_s  # the top, or beyond the histogram: the kept extreme
        return min(LOW_S + (i + 0.5) * BIN_S, self.largest_s)
