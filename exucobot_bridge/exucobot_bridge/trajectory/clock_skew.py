"""Keep the buffer at its target fill although simulation time and robot time drift apart.

Sample durations are simulation time; the loop runs on the robot's clock. If the simulation's
clock runs 0.5 % fast, 0.5 % more samples arrive than are played and an unregulated buffer
overflows (or, the other way round, runs dry). `SkewRegulator` scales the playout rate by a
factor within 1 ± `skew_bound`, proportionally to the low-pass filtered fill error expressed
in seconds of buffered motion, so its time constant (1/gain) does not depend on the sample
rate. `ArrivalJitter` measures inter-arrival jitter for an optional adaptive target fill.
"""

from __future__ import annotations

import math

from exucobot_bridge.errors import ConfigError


class SkewRegulator:
    """Playout-rate factor from the fill error; `factor` is the current value (1 = nominal).

    skew_bound: maximum relative change of the playout rate (0.02 = ±2 %).
    gain_per_s: factor change per second of fill error (the proportional part).
    integral_gain_per_s2: factor change per second per second of fill error (the integral
        part, which learns the clock skew: without it the fill settles skew/gain seconds off
        its set point, 2 samples at 0.5 % and 200 Hz, above lag recovery's skip threshold).
        It integrates only once the proportional part has settled after a playout start
        (`settle_s`, default 2/gain: 4 s): the start's own transient (the buffer starts full)
        would otherwise teach it a skew that is not there, and shorten the delay for the
        integral's slow unwinding. The integral is held within ±skew_bound (no wind-up) and
        kept by `reset`: the skew is the clocks', not the stream's.
    filter_time_constant_s: first-order low-pass on the measured fill (it is a sawtooth).
    """

    def __init__(
        self, skew_bound: float = 0.02, gain_per_s: float = 0.5,
        filter_time_constant_s: float = 0.5, integral_gain_per_s2: float = 0.0,
        settle_s: float | None = None,
    ) -> None:
        if not 0.0 <= skew_bound < 0.5:
            raise ConfigError(f"skew_bound must be in [0, 0.5), got {skew_bound}")
        if not 0.0 <= integral_gain_per_s2 <= 10.0:
            raise ConfigError(f"skew integral gain must be in [0, 10] 1/s², got "
                              f"{integral_gain_per_s2}")
        self.skew_bound = skew_bound
        self.gain_per_s = gain_per_s
        self.integral_gain_per_s2 = integral_gain_per_s2
        self.filter_time_constant_s = filter_time_constant_s
        self.settle_s = 2.0 / gain_per_s if settle_s is None else settle_s
        self.filtered_fill = 0.0
        self.integral = 0.0
        self.factor = 1.0
        self._since_start_s = 0.0

    def reset(self, fill: float, playout_start: bool = False) -> None:
        """Start filtering at `fill`; the rate is the learnt skew alone (the integral). A
        `playout_start` waits `settle_s` again before integrating."""
        self.filtered_fill = fill
        self.factor = 1.0 + self.integral
        if playout_start:
            self._since_start_s = 0.0

    def update(self, fill: float, setpoint: float, mean_duration_s: float, dt_s: float) -> float:
        """Feed the current fill (samples, fractional); return the new playout-rate factor."""
        alpha = dt_s / (self.filter_time_constant_s + dt_s)
        self.filtered_fill += alpha * (fill - self.filtered_fill)
        error_s = (self.filtered_fill - setpoint) * mean_duration_s
        b = self.skew_bound
        self._since_start_s += dt_s
        if self.integral_gain_per_s2 and self._since_start_s >= self.settle_s:
            self.integral = min(b, max(-b, self.integral
                                       + self.integral_gain_per_s2 * error_s * dt_s))
        self.factor = min(1.0 + b, max(1.0 - b, 1.0 + self.gain_per_s * error_s
                                       + self.integral))
        return self.factor


class ArrivalJitter:
    """Decaying peak of |inter-arrival time - sample duration| (s).

    decay_time_s: the peak decays by e every `decay_time_s` without a larger deviation.
    """

    def __init__(self, decay_time_s: float = 30.0) -> None:
        self.decay_time_s = decay_time_s
        self.peak_s = 0.0
        self._last_arrival_ns: int | None = None

    def observe(self, arrival_ns: int, duration_s: float) -> None:
        """Record the arrival time (ns, robot clock) of a sample of `duration_s`."""
        last = self._last_arrival_ns
        self._last_arrival_ns = arrival_ns
        if last is None:
            return
        gap_s = (arrival_ns - last) * 1e-9
        decayed = self.peak_s * math.exp(-max(gap_s, 0.0) / self.decay_time_s)
        self.peak_s = max(abs(gap_s - duration_s), decayed)

    def target_fill(self, mean_duration_s: float, lowest: int, highest: int) -> int:
        """Samples needed to ride out the peak deviation: 1 + ceil(peak / duration), bounded."""
        wanted = 1 + math.ceil(self.peak_s / max(mean_duration_s, 1e-6) - 1e-9)
        return min(highest, max(lowest, wanted))
