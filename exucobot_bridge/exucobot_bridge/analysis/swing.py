"""Swing analysis of a damped oscillation: its peaks and log decrement."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def swing_peaks(t_s: Array, x: Array, after_s: float) -> tuple[Array, Array]:
    """Times (s) and values of the positive local maxima of the 1-D signal `x` after `after_s`
    (x should be a swing about zero). Peaks closer than 0.25 s to a bigger one are dropped."""
    sel = t_s > after_s
    t, v = t_s[sel], x[sel]
    inner = (v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]) & (v[1:-1] > 0.0)
    idx = np.flatnonzero(inner) + 1
    kept: list[int] = []
    for i in idx:
        if kept and t[i] - t[kept[-1]] < 0.25:
            if v[i] > v[kept[-1]]:
                kept[-1] = int(i)
            continue
        kept.append(int(i))
    return t[kept], v[kept]


def log_decrement(t_s: Array, x: Array, after_s: float) -> float:
    """Mean ln(A_i / A_{i+1}) of successive positive peaks of `x` after `after_s`; negative
    when the swing grows. NaN with fewer than two peaks."""
    _, peaks = swing_peaks(t_s, x, after_s)
    if len(peaks) < 2:
        return float("nan")
    return float(np.mean(np.log(peaks[:-1] / peaks[1:])))
