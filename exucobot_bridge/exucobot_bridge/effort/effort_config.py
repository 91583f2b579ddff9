"""Configuration of the effort pipeline (validated, immutable)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from exucobot_bridge.errors import ConfigError


@dataclass(frozen=True)
class EffortFilterConfig:
    """Parameters of :class:`~exucobot_bridge.effort.effort_filter.EffortFilter`.

    Defaults follow the thesis (§3.3.1): S = 10, calibration over about 5 s of the 30 Hz F_ext
    topic, 40 N maximum force (the robot's collision threshold), inverted sign.
    """

    calibration_samples: int = 150
    """Untouched samples averaged for the offset (150 = 5 s at 30 Hz); >= 2."""
    safety_factor: float = 10.0
    """S in threshold = (max - min) * S; >= 0 (0 disables the deadband)."""
    negate: bool = True
    """The robot reports the wrench it applies to compensate; True inverts it to the user's."""
    max_force_n: float = 40.0
    """Norm of the output force is clamped to this (direction kept), N; > 0."""
    max_torque_nm: float = 10.0
    """Norm of the output torque is clamped to this (direction kept), N·m; > 0."""
    spike_force_n: float = 200.0
    """A raw sample with |force| above this is rejected as a spike, N; > max_force_n."""
    spike_torque_nm: float = 50.0
    """A raw sample with |torque| above this is rejected as a spike, N·m; > max_torque_nm."""
    stale_timeout_s: float = 0.15
    """Output is zero when the last accepted sample is older than this, s; > 0."""
    lowpass_cutoff_hz: float | None = None
    """Cutoff of the optional first-order low-pass on the output, Hz; None disables it."""
    deadband_threshold: tuple[float, ...] = (-1.0,) * 6
    """Deadband threshold per axis [fx, fy, fz, tx, ty, tz] (N, N·m) used instead of the
    calibrated (max - min) * S; a negative value keeps the calibrated one (the thesis). For a
    characterised sensor, or replays that must meet the same filter: the calibrated threshold
    is a range statistic of the calibration's noise and varies by about ±20 % between runs."""

    def __post_init__(self) -> None:
        for field in fields(self):
            value = getattr(self, field.name)
            if isinstance(value, float) and not math.isfinite(value):
                raise ConfigError(f"{field.name} must be finite, got {value}")
        if isinstance(self.calibration_samples, bool) or not isinstance(
            self.calibration_samples, int
        ):
            raise ConfigError(
                f"calibration_samples must be an integer, got {self.calibration_samples!r}"
            )
        if self.calibration_samples < 2:
            raise ConfigError(
                f"calibration_samples must be >= 2 (min and max of one sample are equal), "
                f"got {self.calibration_samples}"
            )
        if self.safety_factor < 0.0:
            raise ConfigError(f"safety_factor must be >= 0, got {self.safety_factor}")
        for name in ("max_force_n", "max_torque_nm", "stale_timeout_s"):
            if getattr(self, name) <= 0.0:
                raise ConfigError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.spike_force_n <= self.max_force_n:
            raise ConfigError(
                f"spike_force_n ({self.spike_force_n}) must be > max_force_n ({self.max_force_n})"
            )
        if self.spike_torque_nm <= self.max_torque_nm:
            raise ConfigError(
                f"spike_torque_nm ({self.spike_torque_nm}) must be > max_torque_nm "
                f"({self.max_torque_nm})"
            )
        if len(self.deadband_threshold) != 6 or not all(
            isinstance(v, int | float) and math.isfinite(v) for v in self.deadband_threshold
        ):
            raise ConfigError(
                "deadband_threshold must be 6 finite numbers [fx, fy, fz, tx, ty, tz] "
                f"(negative = calibrated), got {self.deadband_threshold!r}"
            )
        if self.lowpass_cutoff_hz is not None and not self.lowpass_cutoff_hz > 0.0:
            raise ConfigError(
                f"lowpass_cutoff_hz must be > 0 or None, got {self.lowpass_cutoff_hz}"
            )
