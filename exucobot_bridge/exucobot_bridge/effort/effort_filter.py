"""Effort pipeline: measured wrench from the robot -> filtered user wrench in the base frame.

Order of operations for every accepted sample (thesis §3.3.1, with the fixes of issue #4):

1. reject non-finite samples (reason ``non_finite``) and spikes (reason ``spike``), counted;
2. while calibrating: collect the sample, output zero;
3. subtract the calibrated per-axis offset (sensor frame, as measured);
4. soft deadband with the calibrated per-axis threshold (continuous, no jump);
5. negate (the robot reports its compensating wrench) when ``negate``;
6. rotate sensor frame -> base frame (R given per sample; None = already in the base frame);
7. clamp force and torque norms, keeping their directions;
8. optional first-order low-pass.

:meth:`EffortFilter.output` returns the latest result, or zero once it is older than
``stale_timeout_s``. :meth:`EffortFilter.take` is what a simulation step applies: the mean of
the results that arrived since the previous take, else the latest held until stale. Samples
that arrive in a burst (a starved subscriber takes several at once) then still count with their
share of the push instead of all but the last being overwritten: with latest-only, a 5 N push
delivered in bursts to a starved mbs_sim moved the pendulum not at all. The object never reads
a clock: stamps and ``now_ns`` are passed in.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from enum import StrEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.effort.calibration import CalibrationResult, WrenchCalibration
from exucobot_bridge.effort.effort_config import EffortFilterConfig
from exucobot_bridge.effort.low_pass import FirstOrderLowPass
from exucobot_bridge.effort.soft_deadband import clamp_norm, soft_deadband
from exucobot_bridge.frames.rotation import as_rotation_matrix


class RejectReason(StrEnum):
    """Why a raw wrench sample was dropped."""

    BAD_SHAPE = "bad_shape"
    NON_FINITE = "non_finite"
    SPIKE = "spike"


class FilterState(StrEnum):
    CALIBRATING = "calibrating"
    RUNNING = "running"


class SampleResult(NamedTuple):
    """Outcome of :meth:`EffortFilter.update` for one raw sample."""

    accepted: bool
    reason: RejectReason | None
    """Set when the sample was rejected."""
    detail: str
    """Human-readable description for the log line, empty when accepted."""


@dataclass(frozen=True)
class FilteredWrench:
    """User wrench in the robot base frame, ready for the frame mapping to the MBS."""

    force_base_n: tuple[float, float, float]
    torque_base_nm: tuple[float, float, float]
    stamp_ns: int | None
    """Stamp of the sample it came from; None if no sample was accepted yet."""
    fresh: bool
    """False when stale, calibrating or never received: the wrench is then zero."""

    @property
    def force_array(self) -> NDArray[np.float64]:
        return np.array(self.force_base_n)

    @property
    def torque_array(self) -> NDArray[np.float64]:
        return np.array(self.torque_base_nm)


_ZERO3 = (0.0, 0.0, 0.0)


class EffortFilter:
    """Stateful effort pipeline; see the module docstring for the order of the stages."""

    def __init__(self, config: EffortFilterConfig | None = None) -> None:
        self._config = config or EffortFilterConfig()
        self._rejections: Counter[RejectReason] = Counter()
        self._calibration = WrenchCalibration(
            self._config.calibration_samples, self._config.safety_factor
        )
        self._result: CalibrationResult | None = None
        self._low_pass = (
            FirstOrderLowPass(self._config.lowpass_cutoff_hz)
            if self._config.lowpass_cutoff_hz is not None
            else None
        )
        self._latest: FilteredWrench | None = None
        self._accepted_count = 0
        self._pending_sum = np.zeros(6)  # results since the last take(), summed
        self._pending_count = 0

    @property
    def config(self) -> EffortFilterConfig:
        return self._config

    @property
    def state(self) -> FilterState:
        return FilterState.RUNNING if self._result is not None else FilterState.CALIBRATING

    @property
    def calibration(self) -> CalibrationResult | None:
        """The active calibration, None while calibrating."""
        return self._result

    @property
    def calibration_progress(self) -> tuple[int, int]:
        """(samples collected, samples needed) of the current calibration."""
        return self._calibration.collected, self._config.calibration_samples

    @property
    def rejections(self) -> dict[str, int]:
        """Rejected sample counts by reason value (``non_finite``, ``spike``, ``bad_shape``)."""
        return {reason.value: count for reason, count in self._rejections.items()}

    @property
    def accepted_count(self) -> int:
        return self._accepted_count

    def recalibrate(self) -> None:
        """Drop the calibration and collect a new one; output is zero until it completes.

        The robot must be untouched while the new samples arrive.
        """
        self._calibration = WrenchCalibration(
            self._config.calibration_samples, self._config.safety_factor
        )
        self._result = None
        self._latest = None
        self._pending_sum[:] = 0.0
        self._pending_count = 0
        if self._low_pass is not None:
            self._low_pass.reset()

    def update(
        self,
        force_sensor_n: ArrayLike,
        torque_sensor_nm: ArrayLike,
        stamp_ns: int,
        rotation_base_from_sensor: ArrayLike | None = None,
    ) -> SampleResult:
        """Feed one raw sample as reported by the robot.

        Args:
            force_sensor_n: force, shape (3,), N, in the sensor frame (e.g. Franka K-frame).
            torque_sensor_nm: torque, shape (3,), N·m, same frame.
            stamp_ns: sample time, ns, on the same clock as ``output(now_ns)``.
            rotation_base_from_sensor: 3x3 rotation sensor -> base at this sample; None when the
                wrench is already expressed in the base frame.
        """
        try:
            force = np.asarray(force_sensor_n, dtype=float)
            torque = np.asarray(torque_sensor_nm, dtype=float)
        except (TypeError, ValueError) as exc:
            return self._reject(RejectReason.BAD_SHAPE, f"wrench is not numeric: {exc}")
        if force.shape != (3,) or torque.shape != (3,):
            return self._reject(
                RejectReason.BAD_SHAPE,
                f"force and torque must have shape (3,), got {force.shape} and {torque.shape}",
            )
        wrench = np.concatenate([force, torque])
        if not np.all(np.isfinite(wrench)):
            return self._reject(RejectReason.NON_FINITE, f"non-finite wrench {wrench.tolist()}")
        force_norm = float(np.linalg.norm(wrench[:3]))
        torque_norm = float(np.linalg.norm(wrench[3:]))
        if force_norm > self._config.spike_force_n:
            return self._reject(
                RejectReason.SPIKE,
                f"|force| = {force_norm:.1f} N exceeds spike_force_n = "
                f"{self._config.spike_force_n} N",
            )
        if torque_norm > self._config.spike_torque_nm:
            return self._reject(
                RejectReason.SPIKE,
                f"|torque| = {torque_norm:.1f} N·m exceeds spike_torque_nm = "
                f"{self._config.spike_torque_nm} N·m",
            )
        self._accepted_count += 1
        if self._result is None:
            if self._calibration.add(wrench):
                self._result = self._with_fixed_threshold(self._calibration.result())
            return SampleResult(True, None, "")
        rotation = (
            np.eye(3)
            if rotation_base_from_sensor is None
            else as_rotation_matrix(rotation_base_from_sensor, "rotation_base_from_sensor")
        )
        latest = self._latest = self._process(wrench, rotation, stamp_ns)
        self._pending_sum[:3] += latest.force_base_n
        self._pending_sum[3:] += latest.torque_base_nm
        self._pending_count += 1
        return SampleResult(True, None, "")

    def output(self, now_ns: int) -> FilteredWrench:
        """The filtered wrench to apply at ``now_ns``; zero (``fresh=False``) when stale."""
        latest = self._latest
        if latest is None or latest.stamp_ns is None:
            return FilteredWrench(_ZERO3, _ZERO3, None, False)
        age_s = (now_ns - latest.stamp_ns) * 1e-9
        if age_s > self._config.stale_timeout_s:
            if self._low_pass is not None:
                self._low_pass.reset()
            return FilteredWrench(_ZERO3, _ZERO3, latest.stamp_ns, False)
        return latest

    def take(self, now_ns: int) -> FilteredWrench:
        """The wrench a simulation step from now on applies: the mean of the results accepted
        since the previous take (stamped with the latest of them), else `output(now_ns)` — the
        latest held until it is stale."""
        count = self._pending_count
        if count == 0 or self._latest is None:
            return self.output(now_ns)
        mean = self._pending_sum / count
        self._pending_sum[:] = 0.0
        self._pending_count = 0
        if count == 1:
            return self._latest
        fx, fy, fz, tx, ty, tz = mean.tolist()
        return FilteredWrench((fx, fy, fz), (tx, ty, tz), self._latest.stamp_ns, True)

    def _with_fixed_threshold(self, result: CalibrationResult) -> CalibrationResult:
        fixed = np.array(self._config.deadband_threshold, dtype=float)
        if np.all(fixed < 0.0):
            return result
        threshold = np.where(fixed >= 0.0, fixed, result.threshold_array)
        return replace(result, threshold=tuple(threshold.tolist()))

    def _process(
        self, wrench: NDArray[np.float64], rotation: NDArray[np.float64], stamp_ns: int
    ) -> FilteredWrench:
        assert self._result is not None
        corrected = soft_deadband(wrench - self._result.offset_array, self._result.threshold_array)
        if self._config.negate:
            corrected = -corrected
        force = clamp_norm(rotation @ corrected[:3], self._config.max_force_n)
        torque = clamp_norm(rotation @ corrected[3:], self._config.max_torque_nm)
        if self._low_pass is not None:
            smoothed = self._low_pass.update(np.concatenate([force, torque]), stamp_ns)
            force, torque = smoothed[:3], smoothed[3:]
        fx, fy, fz = (float(v) for v in force)
        tx, ty, tz = (float(v) for v in torque)
        return FilteredWrench((fx, fy, fz), (tx, ty, tz), stamp_ns, True)

    def _reject(self, reason: RejectReason, detail: str) -> SampleResult:
        self._rejections[reason] += 1
        return SampleResult(False, reason, detail)
