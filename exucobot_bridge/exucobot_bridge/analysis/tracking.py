"""Reference-vs-measured tracking: delay by cross-correlation, RMS error after removing it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class TrackingResult:
    delay_s: float
    """Lag of the measured signal behind the reference that maximises their correlation, s."""
    rms_error_m: float
    """RMS of reference − measured after shifting the measured signal back by `delay_s`, m."""
    peak_reference_m: float
    """Largest |reference − its first value|, m (how much there was to track)."""


def tracking(t_ref_s: ArrayLike, ref_m: ArrayLike, t_meas_s: ArrayLike, meas_m: ArrayLike,
             max_lag_s: float = 0.5, grid_s: float = 1e-3) -> TrackingResult:
    """Resample both 1-D signals on a common `grid_s` grid; find the lag in [0, max_lag_s] with
    the largest normalised cross-correlation of their deviations from the mean."""
    t_ref, ref = np.asarray(t_ref_s, float), np.asarray(ref_m, float)
    t_meas, meas = np.asarray(t_meas_s, float), np.asarray(meas_m, float)
    if len(t_ref) < 2 or len(t_meas) < 2:
        raise ValueError("tracking needs at least two samples of each signal")
    start, stop = max(t_ref[0], t_meas[0]), min(t_ref[-1], t_meas[-1])
    grid = np.arange(start, stop, grid_s)
    max_lag = round(max_lag_s / grid_s)
    if len(grid) <= 2 * max_lag:
        raise ValueError(f"signals overlap for {stop - start:.3f} s, too short for a lag search "
                         f"up to {max_lag_s} s")
    r = np.interp(grid, t_ref, ref)
    m = np.interp(grid, t_meas, meas)
    r0, m0 = r - r.mean(), m - m.mean()
    n = len(grid) - max_lag
    scores = [float(np.dot(r0[:n], m0[k:k + n])) for k in range(max_lag + 1)]
    best = int(np.argmax(scores))
    rms = float(np.sqrt(np.mean((r[:n] - m[best:best + n]) ** 2)))
    return TrackingResult(best * grid_s, rms, float(np.abs(ref - ref[0]).max()))


def percentiles(values: ArrayLike, q: tuple[float, ...] = (50.0, 99.0, 100.0)) -> tuple[float, ...]:
    v = np.asarray(values, float)
    return tuple(float(x) for x in np.percentile(v, q)) if len(v) else tuple(np.nan for _ in q)


def crossing_delays_s(t_ref_s: ArrayLike, ref_m: ArrayLike, t_meas_s: ArrayLike,
                      meas_m: ArrayLike, levels_m: ArrayLike) -> np.ndarray:
    """How long after the 1-D reference the measured signal crosses each of `levels_m`, s.

    The i-th crossing of a level by the reference is paired with the i-th crossing of the same
    level by the measured signal (both linearly interpolated between their samples); a level
    crossed a different number of times by the two is paired up to the shorter count. Unlike the
    cross-correlation of :func:`tracking`, this is exact for a pure delay and does not depend on
    the window."""
    def crossings(t: np.ndarray, x: np.ndarray, level: float) -> np.ndarray:
        above = x > level
        i = np.flatnonzero(above[:-1] != above[1:])
        return np.asarray(t[i] + (level - x[i]) * (t[i + 1] - t[i]) / (x[i + 1] - x[i]))

    t_ref, ref = np.asarray(t_ref_s, float), np.asarray(ref_m, float)
    t_meas, meas = np.asarray(t_meas_s, float), np.asarray(meas_m, float)
    out: list[np.ndarray] = []
    for level in np.asarray(levels_m, float):
        a, b = crossings(t_ref, ref, float(level)), crossings(t_meas, meas, float(level))
        n = min(len(a), len(b))
        out.append(b[:n] - a[:n])
    return np.concatenate(out) if out else np.zeros(0)


def rms_after_delay_m(t_ref_s: ArrayLike, ref_m: ArrayLike, t_meas_s: ArrayLike,
                      meas_m: ArrayLike, delay_s: float) -> float:
    """RMS of measured(t) − reference(t − delay_s) over the measured samples whose shifted time
    lies inside the reference, m."""
    t_ref, ref = np.asarray(t_ref_s, float), np.asarray(ref_m, float)
    t_meas, meas = np.asarray(t_meas_s, float), np.asarray(meas_m, float)
    shifted = t_meas - delay_s
    inside = (shifted >= t_ref[0]) & (shifted <= t_ref[-1])
    error = meas[inside] - np.interp(shifted[inside], t_ref, ref)
    return float(np.sqrt(np.mean(error ** 2)))
