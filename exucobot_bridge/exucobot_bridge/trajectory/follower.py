"""The follower: each tick, the command's next state on the way to the reference, within the
limits and never beyond the range the reference has covered.

Every tick the follower plans, per base axis and independently (Ruckig, no synchronisation),
the time-optimal jerk-limited motion from the command's present state (p, v, a) to the
reference's state at this tick, and plays its first tick. A reference within the limits is so
followed exactly (the plan's duration is one tick); one livelier than the limits is followed
as closely as they allow: the plan gives up the amplitude the robot cannot render, it never
chases it with a heuristic.

Time-optimal pursuit alone overshoots where the reference turns faster than the robot can
brake. The follower therefore keeps a rule on each axis: from its state, braking at the
limits stops within the allowed range -- the reference's range over the window
(`WindowedReferenceRange`, [lo, hi]) and where the reference itself would stop braking at
the same limits (without that extension a command on a reference that moves outward could
never stay on it). A step whose brake would leave the allowed range is replaced by the step
of a plan to rest at the range's end it would cross; if even that one leaves it, by the brake
itself. While the allowed range does not shrink, a state that keeps the rule keeps it along
its brake, and the command stays within it (up to `RANGE_TOLERANCE_M`). The extension does
shrink when the model turns harder than the robot can brake: then the command can go beyond
the range by up to the difference (measured in benchmarks/bench_follower.py). A state that
starts outside (a playout starting in motion, a guard that clamped the step) is braked back
by the shortest stop.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from ruckig import (
    ControlInterface,
    InputParameter,
    Result,
    Ruckig,
    RuckigError,
    Synchronization,
    Trajectory,
)

RANGE_TOLERANCE_M = 1e-6
"""How far a brake may end beyond the range and still count as within it, m (rounding)."""

_FRAME_SHARE = 0.95
"""Share of the velocity and acceleration limits a reference's own velocity and acceleration
are clipped to where the follower plans in its frame: the rest is the room the plan of the
offset has (Ruckig refuses a zero one)."""

_ZERO3 = [0.0, 0.0, 0.0]

_MIN_LIMIT = 1e-3
"""Smallest velocity (m/s), acceleration (m/s²) or jerk (m/s³) handed to Ruckig."""


@dataclass(frozen=True)
class AxisLimits:
    """Per-axis translation limits the follower plans within (m/s, m/s², m/s³)."""

    velocity_m_s: tuple[float, float, float]
    acceleration_m_s2: tuple[float, float, float]
    jerk_m_s3: tuple[float, float, float]


class WindowedReferenceRange:
    """Per-axis lowest (`lo`) and highest (`hi`) position the reference took over its last
    `window_s` of included ticks, m (sliding-window extrema: one `include` per tick)."""

    def __init__(self, position_base_m: Sequence[float], window_s: float, tick_s: float) -> None:
        self._window = max(1, round(window_s / tick_s))
        self._n = 0
        self._low: list[deque[tuple[int, float]]] = [deque() for _ in range(3)]
        self._high: list[deque[tuple[int, float]]] = [deque() for _ in range(3)]
        self.lo = [0.0, 0.0, 0.0]
        self.hi = [0.0, 0.0, 0.0]
        self.reset(position_base_m)

    def reset(self, position_base_m: Sequence[float]) -> None:
        """Forget the window; the range is `position_base_m` alone."""
        for d in (*self._low, *self._high):
            d.clear()
        self.include(position_base_m)

    def include(self, position_base_m: Sequence[float]) -> None:
        """Add this tick's reference position; drop what left the window."""
        n = self._n = self._n + 1
        old = n - self._window
        for i in range(3):
            x = float(position_base_m[i])
            low, high = self._low[i], self._high[i]
            while low and low[-1][1] >= x:
                low.pop()
            low.append((n, x))
            while high and high[-1][1] <= x:
                high.pop()
            high.append((n, x))
            if low[0][0] <= old:
                low.popleft()
            if high[0][0] <= old:
                high.popleft()
            self.lo[i] = low[0][1]
            self.hi[i] = high[0][1]


class TimeOptimalFollower:
    """Per tick: the next command state towards the reference, within `AxisLimits` and the
    reference's range (see the module docstring). The follower keeps its own state, as an
    online trajectory generator does (the command is its position's change per tick);
    `reset` puts it where the command went when something else decided it (a limit guard
    that clamped, a playout that starts). `step` returns the same 9-float list every call
    (p, v, a of the next tick; overwritten)."""

    def __init__(self, tick_s: float, limits: AxisLimits) -> None:
        self.tick_s = tick_s
        self._otg = Ruckig(3, tick_s)
        self._plan = InputParameter(3)
        self._plan.synchronization = Synchronization.No
        self._brake = InputParameter(3)
        self._brake.synchronization = Synchronization.No
        self._brake.control_interface = ControlInterface.Velocity
        self._brake.target_velocity = [0.0, 0.0, 0.0]
        self._brake.target_acceleration = [0.0, 0.0, 0.0]
        self._trajectory = Trajectory(3)
        self._brake_trajectory = Trajectory(3)
        self._out = [0.0] * 9
        self._current = [0.0] * 9
        self.failures = 0
        """plans Ruckig could not compute (the step then brakes, or holds the velocity)"""
        self.limited_ticks = 0
        """ticks on which the range bounded the step (a brake replaced the plan on an axis)"""
        self.set_limits(limits)

    def set_limits(self, limits: AxisLimits) -> None:
        """Plan within `limits` from the next step on."""
        v = [max(x, _MIN_LIMIT) for x in limits.velocity_m_s]
        a = [max(x, _MIN_LIMIT) for x in limits.acceleration_m_s2]
        j = [max(x, _MIN_LIMIT) for x in limits.jerk_m_s3]
        self._limits = (v, a, j)
        self._plan.max_jerk = j
        brake = self._brake
        brake.max_velocity = v
        brake.max_acceleration = a
        brake.max_jerk = j

    @property
    def limits(self) -> AxisLimits:
        """The limits the follower plans within at present."""
        v, a, j = self._limits
        return AxisLimits((v[0], v[1], v[2]), (a[0], a[1], a[2]), (j[0], j[1], j[2]))

    def reset(self, current: Sequence[float]) -> None:
        """Plan on from `current` (p, v, a; the command the robot got) from the next step."""
        self._out[:] = [float(x) for x in current[0:9]]

    def step(self, target: Sequence[float], reference_range: WindowedReferenceRange
             ) -> list[float]:
        """The state one tick on from the present one towards `target` (p, v, a of the
        reference), every axis's brake within `reference_range`; it becomes the present
        state."""
        out = self._out
        current = self._current
        current[:] = out
        goal = [float(x) for x in target[0:9]]
        stepped = self._planned_step(goal)
        lo, hi = self._allowed_range(goal, reference_range)
        violating = self._brake_violations(stepped, lo, hi)
        if not violating:
            self._write(stepped, (0, 1, 2))
            return out
        self.limited_ticks += 1
        for i in violating:  # plan to rest at the end of the range the brake would cross
            end = hi[i] if stepped[1][i] > 0.0 or stepped[0][i] > hi[i] else lo[i]
            goal[i], goal[3 + i], goal[6 + i] = end, 0.0, 0.0
        restep = self._planned_step(goal, moving=False)
        still = self._brake_violations(restep, lo, hi)
        self._write(restep, [i for i in range(3) if i not in still])
        if still:
            self._write(self._braked_step(current), still)
        return out

    def _planned_step(self, goal: list[float], moving: bool = True
                      ) -> tuple[list[float], list[float], list[float]]:
        """One tick of the time-optimal plan onto `goal` (p, v, a).

        moving: `goal` is a reference that moves on: the plan is made in its frame (the
        offset from a reference continuing at constant acceleration, brought to zero; the
        limits shifted by the reference's velocity and acceleration, clipped into them: a
        reference livelier than the limits is followed in position). Otherwise `goal` is a
        state to come to (at rest at a range's end)."""
        plan = self._plan
        v_max, a_max, j_max = self._limits
        current = self._current
        frame = [0.0] * 9
        if moving:
            for i in range(3):
                a_room = a_max[i] * _FRAME_SHARE
                a = min(max(goal[6 + i], -a_room), a_room)
                # at the velocity limit the acceleration must not take it further (Ruckig:
                # the velocity plus what its acceleration adds at the jerk limit)
                room = v_max[i] * _FRAME_SHARE - a * a / (2.0 * j_max[i])
                v = min(max(goal[3 + i], -room), room)
                frame[i], frame[3 + i], frame[6 + i] = goal[i], v, a
        plan.current_position = [current[i] - frame[i] for i in range(3)]
        plan.current_velocity = [current[3 + i] - frame[3 + i] for i in range(3)]
        plan.current_acceleration = [current[6 + i] - frame[6 + i] for i in range(3)]
        plan.max_velocity = [v_max[i] - frame[3 + i] for i in range(3)]
        plan.min_velocity = [-v_max[i] - frame[3 + i] for i in range(3)]
        plan.max_acceleration = [a_max[i] - frame[6 + i] for i in range(3)]
        plan.min_acceleration = [-a_max[i] - frame[6 + i] for i in range(3)]
        if moving:
            plan.target_position = plan.target_velocity = plan.target_acceleration = _ZERO3
        else:
            plan.target_position = goal[0:3]
            plan.target_velocity = plan.target_acceleration = _ZERO3
        try:
            result = self._otg.calculate(plan, self._trajectory)
        except RuckigError:
            result = Result.Error
        if result not in (Result.Working, Result.Finished):
            self.failures += 1
            return self._braked_step(current)
        p, v, a = self._trajectory.at_time(self.tick_s)
        t = self.tick_s
        return ([p[i] + frame[i] + t * (frame[3 + i] + 0.5 * t * frame[6 + i]) for i in range(3)],
                [v[i] + frame[3 + i] + t * frame[6 + i] for i in range(3)],
                [a[i] + frame[6 + i] for i in range(3)])

    def _braked_step(self, current: Sequence[float]
                     ) -> tuple[list[float], list[float], list[float]]:
        """One tick of the shortest stop from `current`; if Ruckig cannot plan it, the velocity
        held (the limit guard brakes what is asked)."""
        brake = self._brake
        brake.current_position = current[0:3]
        brake.current_velocity = current[3:6]
        brake.current_acceleration = current[6:9]
        if not self._brake_planned():
            self.failures += 1
            v = list(current[3:6])
            return [current[i] + v[i] * self.tick_s for i in range(3)], v, [0.0, 0.0, 0.0]
        p, v, a = self._brake_trajectory.at_time(self.tick_s)
        return list(p), list(v), list(a)

    def _allowed_range(self, goal: Sequence[float], reference_range: WindowedReferenceRange
                       ) -> tuple[list[float], list[float]]:
        """The range the command's brake must stay in: the reference's range so far and
        where the reference itself comes to rest if it brakes now at the limits (its velocity
        and acceleration clipped into them). A reference within the limits turns no sooner
        than that, so the command on it is never held back; one that turns faster than the
        robot can is followed with the amplitude the limits allow."""
        lo, hi = list(reference_range.lo), list(reference_range.hi)
        v_max, a_max, _ = self._limits
        t = self.tick_s  # the step's state is one tick on: so is the reference's brake
        v = [min(max(goal[3 + i], -v_max[i]), v_max[i]) for i in range(3)]
        a = [min(max(goal[6 + i], -a_max[i]), a_max[i]) for i in range(3)]
        brake = self._brake
        brake.current_position = [goal[i] + t * (v[i] + 0.5 * t * a[i]) for i in range(3)]
        brake.current_velocity = [min(max(v[i] + t * a[i], -v_max[i]), v_max[i])
                                  for i in range(3)]
        brake.current_acceleration = a
        if self._brake_planned():
            for i, e in enumerate(self._brake_trajectory.position_extrema):
                lo[i] = min(lo[i], e.min)
                hi[i] = max(hi[i], e.max)
        return lo, hi

    def _brake_planned(self) -> bool:
        try:
            result = self._otg.calculate(self._brake, self._brake_trajectory)
        except RuckigError:
            return False
        return result in (Result.Working, Result.Finished)

    def _brake_violations(self, state: tuple[list[float], list[float], list[float]],
                          lo: Sequence[float], hi: Sequence[float]) -> list[int]:
        """Axes on which the shortest stop from `state` leaves [lo, hi] (by more than the
        tolerance) further than the state itself already is."""
        brake = self._brake
        brake.current_position, brake.current_velocity, brake.current_acceleration = state
        if not self._brake_planned():
            return [0, 1, 2]
        extrema = self._brake_trajectory.position_extrema
        bad = []
        p = state[0]
        for i in range(3):
            e = extrema[i]
            top = max(hi[i], p[i]) + RANGE_TOLERANCE_M  # outside already: no further out
            bottom = min(lo[i], p[i]) - RANGE_TOLERANCE_M
            if e.max > top or e.min < bottom:
                bad.append(i)
        return bad

    def _write(self, state: tuple[list[float], list[float], list[float]],
               axes: Sequence[int]) -> None:
        out = self._out
        p, v, a = state
        for i in axes:
            out[i], out[3 + i], out[6 + i] = p[i], v[i], a[i]


def distance_m(a: Sequence[float], b: Sequence[float]) -> float:
    """Euclidean distance of two positions' first three coordinates, m."""
    return math.sqrt((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2 + (a[2] - b[2]) ** 2)
