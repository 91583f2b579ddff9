"""Admission check of reference samples: bad input is rejected with a reason, never raised.

A sample is rejected if any number is NaN/inf, its duration is ≤ 0 or above the bound, its
position lies outside the workspace (a box in the base frame and a sphere around the shoulder),
its velocity/acceleration exceed `limit_factor` times the robot's limits, or it jumps further
from the previous accepted sample than `limit_factor` times the robot's velocity limit covers
in the elapsed simulation time (plus a small slack). The streamer admits livelier samples than
the robot can follow (StreamerConfig.admission_factor) and follows them within its limits;
only what no model the robot renders would ask for is refused.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from exucobot_bridge.trajectory.limit_profiles import LimitProfile
from exucobot_bridge.trajectory.reference_sample import ReferenceSample, Vector3


class RejectReason(enum.Enum):
    """Why a sample was not admitted."""

    NON_FINITE = "non-finite value (NaN or inf)"
    DURATION_NOT_POSITIVE = "duration <= 0"
    DURATION_TOO_LONG = "duration above max_duration_s"
    OUTSIDE_WORKSPACE = "position outside the workspace"
    EXCEEDS_LIMITS = "velocity or acceleration above admission_factor times the robot's limits"
    INFEASIBLE_JUMP = "position jump beyond admission_factor times the robot's velocity limit"


@dataclass(frozen=True)
class Workspace:
    """Admissible positions: inside the box and within `radius_m` of `center_base_m`."""

    box_min_base_m: Vector3
    box_max_base_m: Vector3
    center_base_m: Vector3
    radius_m: float

    def contains(self, p: Vector3) -> bool:
        lo, hi, c = self.box_min_base_m, self.box_max_base_m, self.center_base_m
        for i in range(3):
            if not lo[i] <= p[i] <= hi[i]:
                return False
        dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
        return dx * dx + dy * dy + dz * dz <= self.radius_m * self.radius_m


def _norm(v: Vector3) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


class SampleValidator:
    """Stateful check: remembers the last accepted sample for the jump test.

    start_position_base_m: where the robot is; the first sample may be at most
    `start_tolerance_m` plus the distance reachable in its duration away from it.
    jump_slack_m: tolerance added to the reachable distance (rounding, sampling).
    limit_factor: ≥ 1, how many times the profile's velocity and acceleration are admitted.
    """

    def __init__(
        self,
        profile: LimitProfile,
        workspace: Workspace,
        max_duration_s: float,
        start_position_base_m: Vector3,
        start_tolerance_m: float = 0.05,
        jump_slack_m: float = 0.002,
        limit_factor: float = 1.0,
    ) -> None:
        self._max_velocity_m_s = limit_factor * profile.translation_velocity_m_s
        self._max_acceleration_m_s2 = limit_factor * profile.translation_acceleration_m_s2
        self._workspace = workspace
        self._max_duration_s = max_duration_s
        self._start = start_position_base_m
        self._start_tolerance_m = start_tolerance_m
        self._jump_slack_m = jump_slack_m
        self._last: ReferenceSample | None = None

    def rebase(self, position_base_m: Vector3) -> None:
        """Forget the history: the next sample is judged against `position_base_m`."""
        self._start = position_base_m
        self._last = None

    def check(self, s: ReferenceSample) -> RejectReason | None:
        """None if `s` is admissible (and becomes the reference for the next), else why not."""
        values = (
            s.sim_time_s,
            s.duration_s,
            *s.position_base_m,
            *s.velocity_base_m_s,
            *s.acceleration_base_m_s2,
            *s.jerk_base_m_s3,
        )
        if not all(math.isfinite(x) for x in values):
            return RejectReason.NON_FINITE
        if s.duration_s <= 0.0:
            return RejectReason.DURATION_NOT_POSITIVE
        if s.duration_s > self._max_duration_s:
            return RejectReason.DURATION_TOO_LONG
        if not self._workspace.contains(s.position_base_m):
            return RejectReason.OUTSIDE_WORKSPACE
        if (
            _norm(s.velocity_base_m_s) > self._max_velocity_m_s
            or _norm(s.acceleration_base_m_s2) > self._max_acceleration_m_s2
        ):
            return RejectReason.EXCEEDS_LIMITS
        last = self._last
        if last is None:
            origin, elapsed_s, slack = self._start, s.duration_s, self._start_tolerance_m
        else:
            origin, slack = last.position_base_m, self._jump_slack_m
            elapsed_s = max(s.sim_time_s - last.sim_time_s, s.duration_s)
        q = s.position_base_m
        jump = _norm((q[0] - origin[0], q[1] - origin[1], q[2] - origin[2]))
        if jump > self._max_velocity_m_s * elapsed_s + slack:
            return RejectReason.INFEASIBLE_JUMP
        if last is None or s.sequence > last.sequence:
            self._last = s
        return None
