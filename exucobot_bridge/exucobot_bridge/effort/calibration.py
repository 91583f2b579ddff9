"""Calibration of the wrench sensor while the robot is untouched (thesis §3.3.1, eq. 3.11).

The robot reports a pose-dependent static wrench even when nobody touches it (thesis Table 3.1).
Over N untouched samples the per-axis mean becomes the offset, and the per-axis noise band
``(max - min) * S`` (S = 10, the thesis's safety factor) becomes the deadband threshold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ExucobotBridgeError


class CalibrationIncompleteError(ExucobotBridgeError):
    """The calibration result was asked for before enough samples were collected."""


@dataclass(frozen=True)
class CalibrationResult:
    """Per-axis offset and deadband threshold, order [fx, fy, fz, tx, ty, tz] (N, N·m)."""

    offset: tuple[float, ...]
    """Mean of the untouched samples, sensor frame as measured (sign not yet inverted)."""
    threshold: tuple[float, ...]
    """(max - min) * safety_factor per axis, >= 0."""
    sample_count: int

    @property
    def offset_array(self) -> NDArray[np.float64]:
        return np.array(self.offset)

    @property
    def threshold_array(self) -> NDArray[np.float64]:
        return np.array(self.threshold)


class WrenchCalibration:
    """Collects ``sample_count`` untouched wrench samples and computes a :class:`CalibrationResult`.

    Samples are 6-vectors [fx, fy, fz, tx, ty, tz] in the sensor frame; the caller rejects
    non-finite samples and spikes before adding them.
    """

    def __init__(self, sample_count: int, safety_factor: float) -> None:
        self._sample_count = sample_count
        self._safety_factor = safety_factor
        self._samples: list[NDArray[np.float64]] = []

    @property
    def is_complete(self) -> bool:
        return len(self._samples) >= self._sample_count

    @property
    def collected(self) -> int:
        return len(self._samples)

    def add(self, wrench_sensor: ArrayLike) -> bool:
        """Add one sample (shape (6,)); return True once the calibration is complete."""
        if not self.is_complete:
            self._samples.append(np.array(wrench_sensor, dtype=float).reshape(6))
        return self.is_complete

    def result(self) -> CalibrationResult:
        if not self.is_complete:
            raise CalibrationIncompleteError(
                f"calibration has {len(self._samples)} of {self._sample_count} samples"
            )
        data = np.stack(self._samples)
        offset = data.mean(axis=0)
        threshold = (data.max(axis=0) - data.min(axis=0)) * self._safety_factor
        return CalibrationResult(
            tuple(offset.tolist()), tuple(threshold.tolist()), len(self._samples)
        )
