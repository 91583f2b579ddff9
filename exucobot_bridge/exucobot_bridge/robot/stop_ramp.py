"""A jerk-limited ramp of a Cartesian velocity command down to rest, for `finish()` and braking.

Each of the six twist components follows the quintic in time that starts at the current command
(value v0, slope a0, curvature 0) and ends at rest (0, 0, 0) after T. T is the shortest duration
(on a 1.2× grid from a lower bound) for which the sampled 1 ms commands, judged like the robot
judges them (norms of backward-Euler differences), stay within the profile's Cartesian limits.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from exucobot_bridge.trajectory.limit_profiles import LimitProfile

MAX_DURATION_S = 10.0


def _group_limits(limits: LimitProfile, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(velocity, acceleration, jerk) limits of the [translation, rotation] groups, scaled."""
    scale = 1.0 - margin
    v = np.array([limits.translation_velocity_m_s, limits.rotation_velocity_rad_s]) * scale
    a = np.array([limits.translation_acceleration_m_s2, limits.rotation_acceleration_rad_s2])
    j = np.array([limits.translation_jerk_m_s3, limits.rotation_jerk_rad_s3])
    return v, a * scale, j * scale


def _group_norms(values: np.ndarray) -> np.ndarray:
    """(N, 2) Euclidean norms of the translational and rotational halves of (N, 6) rows."""
    return np.stack(
        [np.linalg.norm(values[:, :3], axis=1), np.linalg.norm(values[:, 3:], axis=1)], axis=1
    )


def _quintic_samples(v0: np.ndarray, a0: np.ndarray, duration_s: float, dt_s: float) -> np.ndarray:
    """(N, 6) samples at t = dt, 2 dt, ..., N dt >= duration of the quintic (v0, a0, 0) -> 0."""
    n = max(1, math.ceil(duration_s / dt_s - 1e-9))
    tau = np.minimum(np.arange(1, n + 1) * dt_s / duration_s, 1.0)[:, None]
    # Hermite quintic basis for value and slope at tau = 0 with everything zero at tau = 1.
    h_value = 1.0 - 10.0 * tau**3 + 15.0 * tau**4 - 6.0 * tau**5
    h_slope = tau - 6.0 * tau**3 + 8.0 * tau**4 - 3.0 * tau**5
    return cast("np.ndarray", h_value * v0[None, :] + h_slope * duration_s * a0[None, :])


def stop_ramp(
    twist0: np.ndarray,
    accel0: np.ndarray,
    limits: LimitProfile,
    dt_s: float = 1e-3,
    margin: float = 0.05,
) -> np.ndarray:
    """Commands (N, 6), one per tick after the current one, that bring `twist0` to rest.

    Args:
        twist0: (6,) last commanded twist [m/s, rad/s].
        accel0: (6,) its last backward-Euler difference [m/s², rad/s²].
        limits: Cartesian limits the ramp must respect.
        dt_s: control period, s.
        margin: fraction kept below each limit.

    The last row is exactly zero. Raises ValueError when no ramp within 10 s exists (the start
    already breaks the limits).
    """
    v0 = np.asarray(twist0, dtype=float)
    a0 = np.asarray(accel0, dtype=float)
    v_lim, a_lim, j_lim = _group_limits(limits, margin)
    if not np.any(v0) and not np.any(a0):
        return np.zeros((1, 6))
    v_norm, a_norm = _group_norms(v0[None, :])[0], _group_norms(a0[None, :])[0]
    # Lower bounds from the quintic's peak slope (1.875 v0/T) and its initial jerk (60 v0/T³).
    duration = max(
        2.0 * dt_s,
        float(np.max(1.875 * v_norm / a_lim)),
        float(np.max(np.cbrt(60.0 * v_norm / j_lim))),
        float(np.max(a_norm / a_lim)) * 0.1,
    )
    previous = np.vstack([v0 - a0 * dt_s, v0])
    while duration <= MAX_DURATION_S:
        samples = _quintic_samples(v0, a0, duration, dt_s)
        # one more zero after the ramp: the robot keeps judging after motion_finished
        seq = np.vstack([previous, samples, np.zeros((1, 6))])
        accel = np.diff(seq, axis=0) / dt_s
        jerk = np.diff(accel, axis=0) / dt_s
        if (
            np.all(_group_norms(samples) <= v_lim + 1e-12)
            and np.all(_group_norms(accel[1:]) <= a_lim)
            and np.all(_group_norms(jerk) <= j_lim)
        ):
            samples[-1] = 0.0
            return samples
        duration *= 1.2
    raise ValueError(f"no stop ramp within {MAX_DURATION_S} s from twist {v0} accel {a0}")
