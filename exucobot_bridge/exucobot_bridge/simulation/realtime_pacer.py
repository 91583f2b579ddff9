"""Real-time pacing of a step-wise simulation, with the clock passed in.

Why not Exudyn's ``timeIntegration.simulateInRealtime`` (thesis §5.2): it acts inside Exudyn's
own solve loop (``SolveDynamic``), which blocks the caller for the whole simulation and reports
nothing about lag. With the step-wise API used here (``MainSolverImplicitSecondOrder.SolveSteps``
per chunk) it has no effect at all: measured with Exudyn 1.13.6, 33-step chunks ran at ~80x real
time with the flag set. So pacing is done outside Exudyn: the caller (a ROS timer) asks the
pacer how far the simulation should be now and advances it there; the pacer reports how far
behind real time the simulation is and the real-time factors.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

from exucobot_bridge.errors import ConfigError

ClockNs = Callable[[], int]
"""A monotonic clock returning integer nanoseconds (e.g. ``time.monotonic_ns``)."""


class SteppableSimulation(Protocol):
    """What the pacer drives (InteractiveModel satisfies it)."""

    @property
    def sim_time_s(self) -> float: ...

    def advance_to(self, sim_time_s: float) -> int: ...


class PacingReport(NamedTuple):
    """Outcome of one :meth:`RealtimePacer.advance` call."""

    sim_time_s: float
    """Simulation time reached, s."""
    lag_s: float
    """Real time (scaled by the target factor) minus simulation time after the chunk, s; about
    one step when keeping up, growing when the simulation is too slow."""
    behind: bool
    """lag_s exceeded max_lag_s."""
    compute_realtime_factor: float
    """Simulated time / wall time spent computing this chunk (the raw speed, e.g. 100x); inf when
    nothing was computed."""
    realtime_factor: float
    """Simulated time / wall time since start (about the target factor when keeping up)."""
    resynced: bool
    """The lag exceeded resync_lag_s, so the pacer dropped the missing time (counted)."""


class RealtimePacer:
    """Keeps a step-wise simulation at ``realtime_factor`` x wall-clock time.

    Usage in a node timer::

        pacer = RealtimePacer(time.monotonic_ns)
        pacer.start(model.sim_time_s)
        ...  # each tick:
        report = pacer.advance(model)
        if report.behind: log(...)

    The pacer never sleeps; the caller's timer sets the tick rate.
    """

    def __init__(
        self,
        clock_ns: ClockNs,
        *,
        realtime_factor: float = 1.0,
        max_lag_s: float = 0.05,
        resync_lag_s: float = 0.5,
    ) -> None:
        if not (math.isfinite(realtime_factor) and realtime_factor > 0.0):
            raise ConfigError(f"realtime_factor must be > 0, got {realtime_factor}")
        if not (math.isfinite(max_lag_s) and max_lag_s > 0.0):
            raise ConfigError(f"max_lag_s must be > 0, got {max_lag_s}")
        if not (math.isfinite(resync_lag_s) and resync_lag_s >= max_lag_s):
            raise ConfigError(
                f"resync_lag_s must be >= max_lag_s ({max_lag_s}), got {resync_lag_s}"
            )
        self._clock_ns = clock_ns
        self._factor = realtime_factor
        self._max_lag_s = max_lag_s
        self._resync_lag_s = resync_lag_s
        self._anchor_wall_ns: int | None = None
        self._anchor_sim_s = 0.0
        self._start_wall_ns = 0
        self._start_sim_s = 0.0
        self._behind_count = 0
        self._resync_count = 0
        self._dropped_s = 0.0

    @property
    def behind_count(self) -> int:
        """Number of advance() calls that ended more than max_lag_s behind."""
        return self._behind_count

    @property
    def resync_count(self) -> int:
        return self._resync_count

    @property
    def dropped_time_s(self) -> float:
        """Total real time (scaled) given up by resyncs, s."""
        return self._dropped_s

    def start(self, sim_time_s: float = 0.0) -> None:
        """Anchor simulation time ``sim_time_s`` to the current clock reading."""
        now = self._clock_ns()
        self._anchor_wall_ns = now
        self._anchor_sim_s = sim_time_s
        self._start_wall_ns = now
        self._start_sim_s = sim_time_s

    def target_sim_time_s(self, now_ns: int | None = None) -> float:
        """Simulation time that corresponds to ``now_ns`` (default: the clock now)."""
        if self._anchor_wall_ns is None:
            raise ConfigError("RealtimePacer.start() must be called before use")
        now = self._clock_ns() if now_ns is None else now_ns
        return self._anchor_sim_s + (now - self._anchor_wall_ns) * 1e-9 * self._factor

    def advance(self, simulation: SteppableSimulation) -> PacingReport:
        """Advance ``simulation`` to the current real-time target and report the lag."""
        before_ns = self._clock_ns()
        sim_before = simulation.sim_time_s
        # never compute more than resync_lag_s in one call (a long stall would block the caller)
        target_s = min(self.target_sim_time_s(before_ns), sim_before + self._resync_lag_s)
        simulation.advance_to(target_s)
        after_ns = self._clock_ns()
        sim_after = simulation.sim_time_s
        compute_s = (after_ns - before_ns) * 1e-9
        advanced_s = sim_after - sim_before
        compute_factor = advanced_s / compute_s if compute_s > 0.0 else math.inf
        lag_s = self.target_sim_time_s(after_ns) - sim_after
        behind = lag_s > self._max_lag_s
        if behind:
            self._behind_count += 1
        resynced = lag_s > self._resync_lag_s
        if resynced:
            self._resync_count += 1
            self._dropped_s += lag_s
            self._anchor_wall_ns = after_ns
            self._anchor_sim_s = sim_after
        wall_total_s = (after_ns - self._start_wall_ns) * 1e-9
        realtime_factor = (
            (sim_after - self._start_sim_s) / wall_total_s if wall_total_s > 0.0 else math.inf
        )
        return PacingReport(sim_after, lag_s, behind, compute_factor, realtime_factor, resynced)
