"""The robot's own lag, identified online from what was commanded and what it did.

A robot that follows a velocity command through a first-order lag of time constant τ (the
mock Panda's model; a real robot's joint controllers and libfranka's filter behave alike to
first order) is behind the commanded position by e = p_cmd − p_meas = τ · v + c, v the
commanded velocity (slowly varying) and c a static offset. `LagEstimator` fits τ (and c, per
axis) by least squares over an exponentially weighted window of ticks: τ = Σ cov(e_i, v_i) /
Σ var(v_i). It is converged while the window holds motion enough to tell τ from noise
(`min_speed_m_s` RMS) and the fit is within [0, `max_lag_s`]; until it first is, it says so
(`identified` False) and `lag_s` is the stated default; after, at rest, the last converged
fit stands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from exucobot_bridge.errors import ConfigError


class LagEstimator:
    """Online least-squares estimate of the robot's lag (s). Time passes in as ticks: one
    `update` per control tick."""

    def __init__(self, default_lag_s: float = 0.015, window_s: float = 2.0,
                 tick_s: float = 0.001, min_speed_m_s: float = 0.01,
                 max_lag_s: float = 0.2) -> None:
        if not 0.0 <= default_lag_s <= max_lag_s:
            raise ConfigError(f"lag estimator default_lag_s={default_lag_s!r} must be in "
                              f"[0, max_lag_s={max_lag_s}] s")
        if not window_s > tick_s > 0.0:
            raise ConfigError(f"lag estimator window_s={window_s!r} must exceed tick_s="
                              f"{tick_s!r} > 0")
        self.default_lag_s = default_lag_s
        self.max_lag_s = max_lag_s
        self._k = tick_s / window_s
        self._min_var = min_speed_m_s * min_speed_m_s
        self._mean_e = [0.0, 0.0, 0.0]
        self._mean_v = [0.0, 0.0, 0.0]
        self._cov = [0.0, 0.0, 0.0]
        self._var = [0.0, 0.0, 0.0]
        self._weight = 0.0  # how much of the window the moments hold (0 -> 1)
        self._held_s: float | None = None  # the last converged fit

    def update(self, commanded_position_base_m: Sequence[float] | NDArray[np.float64],
               commanded_velocity_base_m_s: Sequence[float] | NDArray[np.float64],
               measured_position_base_m: Sequence[float] | NDArray[np.float64]) -> None:
        """One tick: the commanded position and velocity and the measured position (m, m/s)
        of the same tick."""
        k = self._k
        first = self._weight == 0.0
        self._weight += k * (1.0 - self._weight)
        if first:  # the means start at the first tick's values: no transient from zero
            for i in range(3):
                self._mean_e[i] = commanded_position_base_m[i] - measured_position_base_m[i]
                self._mean_v[i] = commanded_velocity_base_m_s[i]
            return
        for i in range(3):
            e = commanded_position_base_m[i] - measured_position_base_m[i]
            v = commanded_velocity_base_m_s[i]
            de, dv = e - self._mean_e[i], v - self._mean_v[i]
            self._mean_e[i] += k * de
            self._mean_v[i] += k * dv
            # exponentially weighted (co)variances (West's update)
            self._cov[i] = (1.0 - k) * (self._cov[i] + k * de * dv)
            self._var[i] = (1.0 - k) * (self._var[i] + k * dv * dv)

    @property
    def fitted_lag_s(self) -> float:
        """The least-squares fit, s (NaN while the window held no motion)."""
        var = sum(self._var)
        return sum(self._cov) / var if var > 0.0 else math.nan

    @property
    def converged(self) -> bool:
        """The window held enough motion and the fit is a plausible lag."""
        var = sum(self._var) / max(self._weight, 1e-12)
        lag = self.fitted_lag_s
        return var >= self._min_var and 0.0 <= lag <= self.max_lag_s

    @property
    def fed(self) -> bool:
        """`update` has been called: the measured motion is known to the estimator."""
        return self._weight > 0.0

    @property
    def identified(self) -> bool:
        """The fit has converged at least once (`lag_s` is then the robot's, not the
        default)."""
        self._hold()
        return self._held_s is not None

    @property
    def lag_s(self) -> float:
        """The fit while converged; once motion stops, the last converged fit (the robot did
        not change because it rests); never converged: the stated default, s."""
        self._hold()
        return self._held_s if self._held_s is not None else self.default_lag_s

    def _hold(self) -> None:
        if self.converged:
            self._held_s = self.fitted_lag_s
