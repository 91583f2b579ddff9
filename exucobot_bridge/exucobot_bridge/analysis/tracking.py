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
