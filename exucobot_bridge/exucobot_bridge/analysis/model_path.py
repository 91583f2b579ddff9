"""How far the robot was from the model's path: the measured end effector against the
reference samples mbs_sim sent (the model's UIP, before transport, buffer and any blend),
with the one delay between them removed that fits best.

What a user sees in a recording (the end effector beside the model); the figure the bridge's
episode log must agree with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PathDistance:
    """delay_s: the delay removed, s. largest_m, rms_m: the end effector's distance from the
    delayed path, m. beyond_range_m: how far it went beyond the range the path covered on any
    base axis, m (<= 0: never)."""

    delay_s: float
    largest_m: float
    rms_m: float
    beyond_range_m: float


def path_distance(t_s: Array, measured_base_m: Array, sample_t_s: Array,
                  sample_position_base_m: Array, max_delay_s: float = 0.2,
                  step_s: float = 0.001) -> PathDistance:
    """The end effector (`measured_base_m` at `t_s`) against the sample path (positions at
    the times they were sent), the delay in [0, max_delay_s] that minimises the RMS
    distance removed."""
    ts, ps = np.asarray(sample_t_s), np.asarray(sample_position_base_m)
    meas = np.asarray(measured_base_m)
    best: tuple[float, float, float] | None = None
    for delay in np.arange(0.0, max_delay_s + step_s / 2, step_s):
        t = np.asarray(t_s) - delay
        on = (t >= ts[0]) & (t <= ts[-1])
        if on.sum() < 2:
            continue
        ref = np.stack([np.interp(t[on], ts, ps[:, i]) for i in range(3)], axis=1)
        d = np.linalg.norm(meas[on] - ref, axis=1)
        rms = float(np.sqrt((d * d).mean()))
        if best is None or rms < best[1]:
            best = (float(delay), rms, float(d.max()))
    if best is None:
        raise ValueError("path_distance: the run and the samples do not overlap")
    on = np.asarray(t_s) >= ts[0]
    lo, hi = ps.min(axis=0), ps.max(axis=0)
    beyond = float(max((meas[on] - hi).max(), (lo - meas[on]).max()))
    return PathDistance(best[0], best[2], best[1], beyond)
