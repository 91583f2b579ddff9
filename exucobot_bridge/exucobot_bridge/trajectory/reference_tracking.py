"""Following a reference the robot cannot follow exactly: a limit-respecting pursuit.

When the guard has to clamp the wished twist (the model asks for more velocity, acceleration
or jerk than the envelope allows), playing the clamped wish leaves an offset the reference
never corrects: the command lags, overshoots at each reversal and stays off by what it lost.
The tracker instead re-plans every tick, with Ruckig's online interface (`Ruckig.update`, one
control cycle), a time-optimal trajectory from the commanded state to the reference's present
state (position, velocity, acceleration; target velocity and acceleration clipped to the
limits), and wishes the first cycle of it. When the plan to the reference is no longer than
`rejoin_s` the command is back on it: the streamer plays the reference again.

Per-axis limits are `fraction` of the envelope's norm limits, or of what the joint limits
allow along each axis at the present configuration (`set_axis_limits`); a diagonal plan can
exceed what the guard allows, which then clamps (the next plan starts from what was
commanded).

An episode (from the first clamp to the rejoin) is summarised by `TrackingEpisode`: how long
the command was off the reference and how far at most.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ruckig import ControlInterface, InputParameter, OutputParameter, Result, Ruckig

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.limit_profiles import LimitProfile


@dataclass(frozen=True)
class TrackingEpisode:
    """One time off the reference: started at `start_ns` (loop clock), lasted `duration_s`,
    the commanded position was at most `max_offset_m` from the reference."""

    start_ns: int
    duration_s: float
    max_offset_m: float


class ReferenceTracker:
    """Per-tick pursuit of a moving reference state within the envelope's limits.

    profile: the envelope (its translation limits). tick_s: the control cycle, s.
    fraction: share of each norm limit given to every axis (the guard clamps the norm).
    rejoin_s: a plan to the reference this short means the command is back on it, s; so does
    a position within `rejoin_offset_m` with a velocity within `rejoin_speed_m_s` of the
    reference's (the guard's discrete steps leave Ruckig a residual it keeps planning for).
    """

    def __init__(self, profile: LimitProfile, tick_s: float, fraction: float = 0.9,
                 rejoin_s: float = 0.002, rejoin_offset_m: float = 1e-4,
                 rejoin_speed_m_s: float = 1e-3) -> None:
        if not 0.0 < fraction <= 1.0:
            raise ConfigError(f"tracking fraction must be in (0, 1], got {fraction}")
        if not rejoin_s > 0.0:
            raise ConfigError(f"rejoin_s must be > 0, got {rejoin_s}")
        self._otg = Ruckig(3, tick_s)
        self._input = InputParameter(3)
        self._output = OutputParameter(3)
        self._input.control_interface = ControlInterface.Position
        self._fraction = fraction
        v, a, j = (profile.translation_velocity_m_s, profile.translation_acceleration_m_s2,
                   profile.translation_jerk_m_s3)
        self.set_axis_limits((v, v, v), (a, a, a), j)
        self._rejoin_s = rejoin_s
        self._rejoin_offset_m = rejoin_offset_m
        self._rejoin_speed_m_s = rejoin_speed_m_s
        self.failures = 0
        self.episodes = 0
        self.active = False
        self.last_episode: TrackingEpisode | None = None
        self._start_ns = 0
        self._max_offset_m = 0.0

    def set_axis_limits(self, velocity_m_s: Sequence[float],
                        acceleration_m_s2: Sequence[float], jerk_m_s3: float) -> None:
        """Pursue within `fraction` of these per-axis limits from now on (m/s, m/s² per base
        axis; m/s³ on each): the envelope's norms, or what the joint limits allow along each
        axis at the present configuration (kinematics/joint_rate_map.py)."""
        f = self._fraction
        self._vmax_axis = [f * x for x in velocity_m_s]
        self._amax_axis = [f * x for x in acceleration_m_s2]
        self._input.max_velocity = self._vmax_axis
        self._input.max_acceleration = self._amax_axis
        self._input.max_jerk = [f * jerk_m_s3] * 3

    def start(self, now_ns: int) -> None:
        """The guard clamped: the command leaves the reference from this tick on."""
        self.active = True
        self.episodes += 1
        self._start_ns = now_ns
        self._max_offset_m = 0.0

    def wish(self, now_ns: int, commanded: Sequence[float],
             reference: Sequence[float]) -> tuple[float, float, float]:
        """The velocity (m/s) to wish this tick, from the commanded state (p, v, a: 9 floats)
        towards the reference state (9 floats). Ends the episode (`active` False) once the
        plan is no longer than `rejoin_s`; then the reference's own velocity is returned."""
        offset = math.dist(commanded[0:3], reference[0:3])
        self._max_offset_m = max(self._max_offset_m, offset)
        if (offset <= self._rejoin_offset_m
                and math.dist(commanded[3:6], reference[3:6]) <= self._rejoin_speed_m_s):
            self._end(now_ns)
            return reference[3], reference[4], reference[5]
        inp = self._input
        inp.current_position = list(commanded[0:3])
        inp.current_velocity = list(commanded[3:6])
        inp.current_acceleration = list(commanded[6:9])
        inp.target_position = list(reference[0:3])
        inp.target_velocity = [min(m, max(-m, x))
                               for x, m in zip(reference[3:6], self._vmax_axis, strict=True)]
        inp.target_acceleration = [min(m, max(-m, x))
                                   for x, m in zip(reference[6:9], self._amax_axis, strict=True)]
        try:
            result = self._otg.update(inp, self._output)
        except Exception:  # RuckigError on an input it cannot take: play the reference
            result = Result.ErrorInvalidInput
        if result not in (Result.Working, Result.Finished):
            self.failures += 1
            self._end(now_ns)
            return reference[3], reference[4], reference[5]
        out = self._output
        if out.trajectory.duration <= self._rejoin_s:
            self._end(now_ns)
            return reference[3], reference[4], reference[5]
        v = out.new_velocity
        return v[0], v[1], v[2]

    def stop(self, now_ns: int) -> None:
        """The streamer left PLAYING (a hold, a ramp, a stop): the episode ends here."""
        if self.active:
            self._end(now_ns)

    def _end(self, now_ns: int) -> None:
        self.active = False
        self.last_episode = TrackingEpisode(self._start_ns, (now_ns - self._start_ns) * 1e-9,
                                            self._max_offset_m)
