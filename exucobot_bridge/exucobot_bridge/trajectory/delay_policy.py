"""What to do when the next sample is not there in time (thesis §3.4.2), as selectable policies.

- Underrun: hold the last commanded velocity (thesis), but only for `hold_timeout_s`; then ramp
  to zero with a jerk-limited profile (`plan_ramp_to_zero`), instead of coasting forever.
- Resume, `ResumePolicy.FULL_DURATION`: the late sample's segment is evaluated as if it had come
  on time (thesis principle 2); the guard absorbs the velocity step, the position drifts.
- Resume, `ResumePolicy.CATCH_UP`: the playout keeps its schedule (the late samples are played
  as if they had come on time, but never so far that fewer than target − 1 stay buffered) and a
  Ruckig blend (`RuckigPlanner.offset_to_zero`) takes the robot from its current commanded state
  onto that moving reference within `blend_fraction` of the limits - the "more sophisticated
  principle" the thesis could not implement. Aiming at the on-schedule (future) reference
  instead of the late sample's state means no time is lost; the same blend starts the playout
  on a reference that is already moving and skips persistent excess fill (streamer.py).
- Drift, `DriftPolicy.REFERENCE`: each segment starts at the previous reference end (thesis
  `allowDrift_ = true`); `DriftPolicy.MEASURED` adds a bounded velocity correction towards the
  measured position (see `drift_correction`).

Ruckig limits are per axis; to respect the robot's norm limits they are the norm limits times
`fraction` / √3 -- except for the stop ramp, which spends the whole norm budget along the
direction of motion: per-axis limits `fraction` × norm limit × w_i with Σ w_i² = 1, w ∝ the
velocity's direction (and enough for the current acceleration), so ‖a‖ and ‖j‖ stay within the
norm limits and a stop along one axis decelerates √3 times harder than the isotropic split.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Synchronization, Trajectory

from exucobot_bridge.trajectory.limit_profiles import LimitProfile

_SQRT3 = math.sqrt(3.0)
_MIN_STOP_WEIGHT = 1e-3
"""Smallest per-axis share of the stop's norm budget: an axis at rest still gets a (tiny)
nonzero limit, which Ruckig needs."""


class ResumePolicy(enum.Enum):
    FULL_DURATION = "full_duration"
    CATCH_UP = "catch_up"


class DriftPolicy(enum.Enum):
    REFERENCE = "reference"
    MEASURED = "measured"


class HoldSegment:
    """Constant velocity from a position: what the robot does during an underrun hold."""

    __slots__ = ("duration_s", "position", "velocity")

    def __init__(self, position: Sequence[float], velocity: Sequence[float], duration_s: float):
        self.position = tuple(position)
        self.velocity = tuple(velocity)
        self.duration_s = duration_s

    def evaluate_into(self, t_s: float, out: list[float]) -> None:
        p, v = self.position, self.velocity
        for i in range(3):
            out[i] = p[i] + v[i] * t_s
            out[3 + i] = v[i]
            out[6 + i] = 0.0
            out[9 + i] = 0.0


class RuckigSegment:
    """A planned Ruckig trajectory with the segment interface (jerk by finite difference)."""

    __slots__ = ("_trajectory", "duration_s")

    _JERK_STEP_S = 1e-5

    def __init__(self, trajectory: Trajectory) -> None:
        self._trajectory = trajectory
        self.duration_s = float(trajectory.duration)

    def evaluate_into(self, t_s: float, out: list[float]) -> None:
        t = min(max(t_s, 0.0), self.duration_s)
        p, v, a = self._trajectory.at_time(t)
        h = self._JERK_STEP_S
        _, _, a_before = self._trajectory.at_time(max(t - h, 0.0))
        for i in range(3):
            out[i] = p[i] + v[i] * (t_s - t)  # beyond the end: continue at the final velocity
            out[3 + i] = v[i]
            out[6 + i] = a[i]
            out[9 + i] = (a[i] - a_before[i]) / h if t > 0.0 else 0.0


class RuckigPlanner:
    """Plans catch-up and stop trajectories within `fraction` of the profile's limits."""

    def __init__(self, profile: LimitProfile, fraction: float = 0.9) -> None:
        self._otg = Ruckig(3)
        self._input = InputParameter(3)
        self.fraction = fraction
        self.set_limits(profile.translation_velocity_m_s, profile.translation_acceleration_m_s2,
                        profile.translation_jerk_m_s3)
        self.failures = 0

    def set_limits(self, velocity_m_s: float, acceleration_m_s2: float,
                   jerk_m_s3: float) -> None:
        """Plan within `fraction` of these translation norms from now on (m/s, m/s², m/s³;
        each axis gets 1/√3 of a norm): the profile's, or the joint limits' worst-direction
        bounds at the present configuration (kinematics/joint_rate_map.py)."""
        fraction = self.fraction
        self.norm_acceleration = fraction * acceleration_m_s2
        self.norm_jerk = fraction * jerk_m_s3
        f = fraction / _SQRT3
        self.max_velocity = f * velocity_m_s
        self.max_acceleration = f * acceleration_m_s2
        self.max_jerk = f * jerk_m_s3
        self._input.max_velocity = [self.max_velocity] * 3
        self._input.max_acceleration = [self.max_acceleration] * 3
        self._input.max_jerk = [self.max_jerk] * 3

    def _start(self, state: Sequence[float]) -> InputParameter:
        inp = self._input
        inp.current_position = list(state[0:3])
        inp.current_velocity = list(state[3:6])
        inp.current_acceleration = list(state[6:9])
        return inp

    def _calculate(self, inp: InputParameter) -> RuckigSegment | None:
        trajectory = Trajectory(3)
        try:
            result = self._otg.calculate(inp, trajectory)
        except Exception:  # RuckigError (not a RuntimeError) on invalid input, e.g. a state
            result = Result.ErrorInvalidInput  # beyond the limits; counted, caller falls back
        if result not in (Result.Working, Result.Finished):
            self.failures += 1
            return None
        return RuckigSegment(trajectory)

    def catch_up(
        self, current: Sequence[float], target: Sequence[float], minimum_duration_s: float
    ) -> RuckigSegment | None:
        """Position-interface plan from state `current` to state `target` (9 floats each)."""
        inp = self._start(current)
        inp.control_interface = ControlInterface.Position
        vmax = self.max_velocity
        inp.target_position = list(target[0:3])
        inp.target_velocity = [min(vmax, max(-vmax, x)) for x in target[3:6]]
        amax = self.max_acceleration
        inp.target_acceleration = [min(amax, max(-amax, x)) for x in target[6:9]]
        inp.minimum_duration = max(minimum_duration_s, 0.0)
        return self._calculate(inp)

    def offset_to_zero(self, offset: Sequence[float]) -> RuckigSegment | None:
        """Time-optimal plan of an offset state (9 floats: Δp, Δv, Δa) to zero, within this
        planner's limits: added to a reference, it blends the robot from where it is onto the
        (moving) reference. States beyond the limits are brought back first (Ruckig)."""
        inp = self._start(offset)
        inp.control_interface = ControlInterface.Position
        inp.target_position = [0.0, 0.0, 0.0]
        inp.target_velocity = [0.0, 0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0, 0.0]
        inp.minimum_duration = None
        # An offset acceleration beyond the limit is clipped at once (Ruckig): a step the
        # guard's jerk limit smooths over a few ticks.
        inp.synchronization = Synchronization.No  # each axis converges as fast as it can
        try:
            return self._calculate(inp)
        finally:
            inp.synchronization = Synchronization.Time

    def ramp_to_zero(self, current: Sequence[float],
                     norm_acceleration_m_s2: float | None = None) -> RuckigSegment | None:
        """Velocity-interface plan from state `current` to rest (zero velocity, acceleration):
        along the direction of motion with the whole norm budget (module docstring) -- this
        planner's, or `norm_acceleration_m_s2` (a stop budget computed for this configuration,
        kinematics/stop_budget.py) -- else (no motion, or an acceleration that budget cannot
        hold) within the isotropic split of this planner's limits."""
        inp = self._start(current)
        inp.control_interface = ControlInterface.Velocity
        inp.target_velocity = [0.0, 0.0, 0.0]
        inp.target_acceleration = [0.0, 0.0, 0.0]
        inp.minimum_duration = None
        # the shares are this planner's: the ones a stop budget was computed for
        weights = self.stop_shares(current[3:6], current[6:9])
        amax = self.norm_acceleration if norm_acceleration_m_s2 is None \
            else norm_acceleration_m_s2
        if weights is not None and any(abs(a) > amax * w for a, w in
                                       zip(current[6:9], weights, strict=True)):
            weights = None  # a budget below the present acceleration: the isotropic split
        if weights is None:
            return self._calculate(inp)
        inp.max_acceleration = [amax * w for w in weights]
        inp.max_jerk = [self.norm_jerk * w for w in weights]
        try:
            return self._calculate(inp)
        finally:
            inp.max_acceleration = [self.max_acceleration] * 3
            inp.max_jerk = [self.max_jerk] * 3

    def stop_shares(self, velocity: Sequence[float],
                    acceleration: Sequence[float]) -> list[float] | None:
        """Unit weights w (Σ w² = 1) along |velocity| that leave every axis' current
        acceleration within its share of this planner's norm budget; None when there is no
        motion or no such split."""
        speed = math.sqrt(sum(v * v for v in velocity))
        if speed < 1e-9:
            return None
        amax = self.norm_acceleration
        raw = [max(abs(v) / speed, abs(a) / amax, _MIN_STOP_WEIGHT)
               for v, a in zip(velocity, acceleration, strict=True)]
        norm = math.sqrt(sum(w * w for w in raw))
        weights = [w / norm for w in raw]
        if any(abs(a) > amax * w for a, w in zip(acceleration, weights, strict=True)):
            return None
        return weights


def stop_time_bound_s(speed_m_s: float, acceleration_m_s2: float, jerk_m_s3: float) -> float:
    """Upper bound on a per-axis jerk-limited stop from rest acceleration at `speed_m_s`."""
    return speed_m_s / acceleration_m_s2 + acceleration_m_s2 / jerk_m_s3


def drift_correction(
    reference: Sequence[float] | np.ndarray,
    measured: Sequence[float] | np.ndarray,
    gain_per_s: float,
    max_speed_m_s: float,
) -> tuple[float, float, float]:
    """Velocity gain·(reference - measured), norm-limited to `max_speed_m_s` (m/s)."""
    cx = gain_per_s * (reference[0] - measured[0])
    cy = gain_per_s * (reference[1] - measured[1])
    cz = gain_per_s * (reference[2] - measured[2])
    n = math.sqrt(cx * cx + cy * cy + cz * cz)
    if n > max_speed_m_s:
        f = max_speed_m_s / n
        return (cx * f, cy * f, cz * f)
    return (cx, cy, cz)
