"""Two runs of the same replayed push compared from the motion's onset: the shape of the response,
not its start latency (which depends on when each process was scheduled).

Times are seconds after the first replayed wrench of each run; positions are (N, k) arrays of
end-effector (or reference) coordinates in the base frame, metres, the first column the push's
axis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

ONSET_THRESHOLD_M = 3e-3
"""About a tenth of the bundled push's swing, well above what the end effector wanders at rest
(0.3-0.44 mm before the push in loaded runs; at 0.5 mm a loaded run once aligned on a wobble and
differed by 20 mm). The crossing is only as exact as the pose rate and the slope allow; the
comparison refines it (`align_s`)."""
GRID_S = 0.005


@dataclass(frozen=True)
class ReplayDifference:
    largest_m: float
    """Largest |a - b| over the compared span and the columns, at the best alignment, m."""
    per_axis_m: tuple[float, ...]
    """The same per column, at that alignment, m."""
    onsets_s: tuple[float, float]
    """When each run left its rest position by the onset threshold, s after its first wrench."""
    swing_m: float
    """Largest excursion of the first run along the first column, m (how much there was)."""


def onset_s(t_s: ArrayLike, axis_m: ArrayLike, threshold_m: float = ONSET_THRESHOLD_M) -> float:
    """When `axis_m` first left its rest (median over the 0.5 s before t = 0) by `threshold_m`."""
    t, p = np.asarray(t_s, float), np.asarray(axis_m, float)
    before = (t > -0.5) & (t < 0.0)
    if not before.any():
        raise ValueError("no samples in the 0.5 s before the first replayed wrench")
    rest = np.median(p[before])
    moved = np.flatnonzero((t > 0.0) & (np.abs(p - rest) > threshold_m))
    if not len(moved):
        raise ValueError(f"the end effector never moved by {threshold_m * 1e3:.1f} mm")
    return float(t[moved[0]])


def replay_difference(t1_s: ArrayLike, p1_m: ArrayLike, t2_s: ArrayLike, p2_m: ArrayLike,
                      compared_s: float, align_s: float = 0.05) -> ReplayDifference:
    """Align the two runs on their onsets (first column), then take the best alignment within
    ±`align_s` (the crossing's own timing error) and the largest difference over the
    `compared_s` after the onset (from 0.2 s before it). Each run must cover that span."""
    t1, t2 = np.asarray(t1_s, float), np.asarray(t2_s, float)
    p1, p2 = np.asarray(p1_m, float).reshape(len(t1), -1), np.asarray(p2_m, float).reshape(
        len(t2), -1)
    o1, o2 = onset_s(t1, p1[:, 0]), onset_s(t2, p2[:, 0])
    for t, o in ((t1, o1), (t2, o2)):
        if t[-1] < o + compared_s:
            raise ValueError(f"a run ends {t[-1]:.2f} s after its first wrench, before the "
                             f"compared span ends ({o + compared_s:.2f} s)")
    grid = np.arange(-0.2, compared_s, GRID_S)
    a = np.column_stack([np.interp(grid + o1, t1, p1[:, k]) for k in range(p1.shape[1])])
    best: np.ndarray | None = None
    for shift in np.arange(-align_s, align_s + 5e-4, 1e-3):
        b = np.column_stack([np.interp(grid + o2 + shift, t2, p2[:, k])
                             for k in range(p2.shape[1])])
        per_axis = np.abs(a - b).max(axis=0)
        if best is None or per_axis.max() < best.max():
            best = per_axis
    assert best is not None
    return ReplayDifference(float(best.max()), tuple(float(v) for v in best), (o1, o2),
                            float(np.abs(a[:, 0] - a[0, 0]).max()))
