"""TrackingWatchdog: is the robot where the bridge's commands should have taken it?

The streamer integrates its own commands (`TickOutput.commanded_position_base_m`, the held
command included when the loop was late), from the robot's measured position at the start. A
robot that executes them is within its controller's lag of that integral (well under a
millimetre at the envelope's speeds). A robot that executes only part of them, stalls, slips, or
a simulator that falls over drifts away without any error of its own: with the whole test suite
on 1.2 cores, franky-sim's FR3 once left the reference path by 535 mm and nothing stopped it.
Above `bound_m` the loop stops within limits and reports `tracking_error_exceeded`.

What is judged is the distance less its slow part: a low-pass of the distance vector with time
constant `BASELINE_S` is subtracted. A robot's execution error that accumulates slowly (the mock
Panda drifts by a few micrometres a second on a steady swing; `drift_policy: measured` exists
for the same reason) is not a fault and would otherwise trip a long session; a stall or a robot
executing a fraction of its commands grows at the commanded speed and is caught within
`bound / speed` (plus a tenth of that for the baseline).

ROS-free; positions in the robot base frame, m; time passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError

TRACKING_ERROR = "tracking_error_exceeded"
BASELINE_S = 10.0
"""Time constant of the slow part of the commanded-measured distance that is not judged, s."""


@dataclass(frozen=True)
class TrackingExceeded:
    """The first tick beyond the bound: distance_m between the commanded and the measured
    end-effector position, the bound, the robot time (ns) and both positions (base frame)."""

    distance_m: float
    bound_m: float
    time_ns: int
    commanded_base_m: tuple[float, float, float]
    measured_base_m: tuple[float, float, float]

    def describe(self) -> str:
        c = ", ".join(f"{v:.4f}" for v in self.commanded_base_m)
        m = ", ".join(f"{v:.4f}" for v in self.measured_base_m)
        return (f"{TRACKING_ERROR}: the end effector is {self.distance_m * 1e3:.2f} mm from where "
                f"the commands should have taken it (bound {self.bound_m * 1e3:.1f} mm; "
                f"commanded [{c}] m, measured [{m}] m in the base frame): stopped within limits")


class TrackingWatchdog:
    """Compares, every tick, the streamer's commanded position with the measured one."""

    def __init__(self, bound_m: float) -> None:
        if not math.isfinite(bound_m) or bound_m <= 0.0:
            raise ConfigError(f"tracking_error_bound_m={bound_m!r} must be a positive distance "
                              "in metres (a few centimetres: the robot's lag is far below it)")
        self.bound_m = bound_m
        self.max_distance_m = 0.0
        """The largest judged distance since the last reset (for the status and the tests)."""
        self._slow = [0.0, 0.0, 0.0]
        self._last_ns: int | None = None

    def check(self, commanded_base_m: np.ndarray, measured_base_m: np.ndarray,
              time_ns: int) -> TrackingExceeded | None:
        dt = 0.0 if self._last_ns is None else max(time_ns - self._last_ns, 0) * 1e-9
        self._last_ns = time_ns
        k = min(dt / BASELINE_S, 1.0)
        slow = self._slow
        dx = float(commanded_base_m[0]) - float(measured_base_m[0])
        dy = float(commanded_base_m[1]) - float(measured_base_m[1])
        dz = float(commanded_base_m[2]) - float(measured_base_m[2])
        ex, ey, ez = dx - slow[0], dy - slow[1], dz - slow[2]
        distance = math.sqrt(ex * ex + ey * ey + ez * ez)
        if distance > self.max_distance_m:
            self.max_distance_m = distance
        if distance <= self.bound_m:  # a NaN position is beyond any bound
            slow[0] += ex * k
            slow[1] += ey * k
            slow[2] += ez * k
            return None
        return TrackingExceeded(
            distance, self.bound_m, time_ns,
            (float(commanded_base_m[0]), float(commanded_base_m[1]), float(commanded_base_m[2])),
            (float(measured_base_m[0]), float(measured_base_m[1]), float(measured_base_m[2])))

    def reset(self) -> None:
        self.max_distance_m = 0.0
        self._slow = [0.0, 0.0, 0.0]
        self._last_ns = None
