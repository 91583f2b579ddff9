"""SimSession: what mbs_sim decides, ROS-free, with time passed in.

One session of an interactive model driven by the robot:

* **waiting** — for the robot's start pose (its EE position in the base frame), a calibrated
  effort filter (the untouched robot's wrench samples) and, before the first start, for
  `wait_for_subscribers` matched subscriptions of the reference stream that have settled for
  `subscribers_settle_s`; every `start_pose_timeout_s` an error names what is still missing;
* **running** — on each sample tick the filtered wrench (base → MBS) is applied at the UIP, the
  model is paced to real time (:class:`RealtimePacer`; falling behind by more than `max_lag_s`
  is reported, at most once a second), and the UIP motion, mapped into the base frame, is the
  next :class:`ReferenceSample`; states are due by :class:`StateSchedule`;
* **paused** — while the robot reports a reflex; after recovery the session waits for a new
  start pose and re-anchors the mapping there (the model continues where it was).

The node (`nodes/mbs_sim.py`) and the simulated-time harness (`harness/system_sim.py`) feed the
same object: messages in, `tick(now_ns, subscribers)` on the sample timer, samples and log
events out. `now_ns` is the sender's wall clock (stamps, effort timing, waiting); the pacer
reads `pacing_clock_ns` (monotonic in the node, the virtual clock in the harness).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.effort import EffortFilter
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.mbs_base_mapping import MbsBaseMapping
from exucobot_bridge.loop.loop_layout import STOPPED_MODES
from exucobot_bridge.model import InteractiveModel, UipState
from exucobot_bridge.simulation.realtime_pacer import ClockNs, RealtimePacer
from exucobot_bridge.simulation.state_schedule import StateSchedule
from exucobot_bridge.trajectory.reference_sample import ReferenceSample

LOG_REPEAT_NS = 1_000_000_000
"""A repeated warning of the same kind is logged at most once per this, ns."""


@dataclass(frozen=True)
class SimSessionConfig:
    """mbs_sim's session parameters (ROS parameters of the same names; ConfigError names one).

    sample_rate_hz: reference samples per second, (0, 1000]. state_rate_hz: MbsState per
    second of simulation time, (0, 1000]. start_pose_timeout_s: how long a wait lasts before it
    is reported (then again after as long), (0, 3600]. wait_for_subscribers: matched reference
    subscriptions the first start waits for, [0, 100]. subscribers_settle_s: how long they must
    have matched (the publisher sees a match before the subscriber does), s. max_lag_s: lag
    behind real time reported as "behind", s. resync_lag_s: lag beyond which the pacer drops
    the missing time instead of computing it, s. base_frame: the frame of poses and wrenches
    accepted, and of the samples sent.
    """

    sample_rate_hz: float = 200.0
    state_rate_hz: float = 60.0
    start_pose_timeout_s: float = 10.0
    wait_for_subscribers: int = 0
    subscribers_settle_s: float = 0.25
    max_lag_s: float = 0.05
    resync_lag_s: float = 0.5
    base_frame: str = "panda_link0"

    def __post_init__(self) -> None:
        for name, high in (("sample_rate_hz", 1000.0), ("state_rate_hz", 1000.0),
                           ("start_pose_timeout_s", 3600.0)):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and 0.0 < value <= high):
                raise ConfigError(f"parameter {name}={value!r} must be in (0, {high:g}]")
        if (not isinstance(self.wait_for_subscribers, int)
                or isinstance(self.wait_for_subscribers, bool)
                or not 0 <= self.wait_for_subscribers <= 100):
            raise ConfigError(f"parameter wait_for_subscribers={self.wait_for_subscribers!r} "
                              "must be in [0, 100] (a whole number)")
        for name in ("subscribers_settle_s", "max_lag_s", "resync_lag_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"parameter {name}={value!r} must be a finite number >= 0 s")
        if self.resync_lag_s < self.max_lag_s or self.max_lag_s <= 0.0:
            raise ConfigError(f"parameter resync_lag_s={self.resync_lag_s!r} must be >= "
                              f"max_lag_s={self.max_lag_s!r} > 0")
        if not self.base_frame:
            raise ConfigError("parameter base_frame must not be empty")

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


class Phase(StrEnum):
    WAITING = "waiting"
    RUNNING = "running"
    PAUSED = "paused"


@dataclass(frozen=True)
class LogEvent:
    """Something the node should log: level and text."""

    level: Literal["info", "warn", "error"]
    text: str


@dataclass(frozen=True)
class SessionTick:
    """What one sample tick produced: the samples to send, in order (none while waiting or
    paused or when no simulation time passed; one normally; one per sample period after a
    stall of the timer), whether a state is due, and what to log."""

    samples: tuple[ReferenceSample, ...]
    state_due: bool
    events: tuple[LogEvent, ...]

    @property
    def sample(self) -> ReferenceSample | None:
        """The last sample of the tick (None if none)."""
        return self.samples[-1] if self.samples else None


class _SampledAdvance:
    """What the pacer drives: the model, advanced in chunks of one sample period when it has
    to catch up by more than 1.5 periods, the UIP motion kept after each chunk. After a stall
    the simulation then sends one sample per period (a burst the bridge's lag recovery takes)
    instead of one sample spanning the stall, which the bridge refuses beyond
    `streamer.max_duration_s`."""

    def __init__(self, model: InteractiveModel, period_s: float) -> None:
        self.model = model
        self.period_s = period_s
        self.points: list[UipState] = []

    @property
    def sim_time_s(self) -> float:
        return self.model.sim_time_s

    def advance_to(self, sim_time_s: float) -> int:
        steps = 0
        while sim_time_s - self.model.sim_time_s > 1.5 * self.period_s:
            taken = self.model.advance_to(self.model.sim_time_s + self.period_s)
            if taken == 0:
                break
            steps += taken
            self.points.append(self.model.uip_state())
        taken = self.model.advance_to(sim_time_s)
        if taken:
            steps += taken
            self.points.append(self.model.uip_state())
        return steps


class SimSession:
    """The mbs_sim decisions around one :class:`InteractiveModel`; see the module docstring."""

    def __init__(self, model: InteractiveModel, effort: EffortFilter,
                 config: SimSessionConfig, pacing_clock_ns: ClockNs) -> None:
        self.model = model
        self.effort = effort
        self.config = config
        self.pacer = RealtimePacer(pacing_clock_ns, max_lag_s=config.max_lag_s,
                                   resync_lag_s=config.resync_lag_s)
        self.mapping: MbsBaseMapping | None = None
        self.start_pose_base_m: NDArray[np.float64] | None = None
        self.paused_reason: str | None = None
        self.sequence = 0
        self.behind_reports = 0
        self.rejected_wrenches = 0
        self._robot_mode = ""
        self._last_sample_sim_s = 0.0
        self.state_schedule = StateSchedule(config.state_rate_hz)
        self._matched_since_ns: int | None = None
        self._waiting_since_ns: int | None = None
        self._waiting_reported_ns: int | None = None
        self._logged_ns: dict[str, int] = {}

    # ------------------------------------------------------------------------------ state
    @property
    def phase(self) -> Phase:
        if self.paused_reason is not None:
            return Phase.PAUSED
        return Phase.RUNNING if self.mapping is not None else Phase.WAITING

    @property
    def needs_start_pose(self) -> bool:
        """True while a start pose is wanted (the node subscribes the 1 kHz pose only then)."""
        return self.mapping is None

    @property
    def needs_subscriber_count(self) -> bool:
        """True while `tick` uses its `subscribers` (before a start: `wait_for_subscribers`);
        the node asks the middleware for the count only then."""
        return self.mapping is None and self.config.wait_for_subscribers > 0

    def _rate_limited(self, key: str, now_ns: int) -> bool:
        last = self._logged_ns.get(key)
        if last is not None and now_ns - last < LOG_REPEAT_NS:
            return True
        self._logged_ns[key] = now_ns
        return False

    # ------------------------------------------------------------------------------ inputs
    def on_pose(self, frame_id: str, position_base_m: ArrayLike, now_ns: int) -> LogEvent | None:
        """The robot's EE position (m) in `frame_id`; kept as start pose while one is needed."""
        if frame_id != self.config.base_frame:
            if self._rate_limited("pose_frame", now_ns):
                return None
            return LogEvent("warn", f"pose in frame '{frame_id}', expected "
                                    f"'{self.config.base_frame}': ignored")
        if self.needs_start_pose:
            self.start_pose_base_m = np.array(position_base_m, dtype=np.float64).reshape(3)
        return None

    def on_wrench(self, frame_id: str, wrench_base: ArrayLike, stamp_ns: int) -> LogEvent | None:
        """The robot's wrench [fx, fy, fz, tx, ty, tz] (N, N·m) in `frame_id` at `stamp_ns`."""
        if frame_id != self.config.base_frame:
            self.rejected_wrenches += 1
            if self._rate_limited("wrench_frame", stamp_ns):
                return None
            return LogEvent("warn", f"wrench in frame '{frame_id}', expected "
                                    f"'{self.config.base_frame}': ignored")
        w = np.asarray(wrench_base, dtype=np.float64)
        result = self.effort.update(w[:3], w[3:], stamp_ns)
        if result.accepted:
            return None
        self.rejected_wrenches += 1
        if self._rate_limited(f"wrench_{result.reason}", stamp_ns):
            return None
        return LogEvent("warn", f"wrench rejected ({result.reason}): {result.detail} "
                                f"({self.rejected_wrenches} rejected so far)")

    def on_robot_status(self, robot_mode: str, last_error: str) -> LogEvent | None:
        """The bridge's status: a reflex, or the bridge's own stop on a tracking error, pauses
        the session; its end re-synchronises it."""
        previous, self._robot_mode = self._robot_mode, robot_mode
        stopped = robot_mode in STOPPED_MODES
        if stopped and self.paused_reason is None:
            self.paused_reason = last_error or "robot error"
            return LogEvent("warn", f"robot stopped ({self.paused_reason}): simulation paused")
        if previous in STOPPED_MODES and not stopped and self.paused_reason is not None:
            self.paused_reason = None
            self.mapping = None  # re-anchored at the next start pose
            self.start_pose_base_m = None
            return LogEvent("info", "robot recovered: re-synchronising the start pose")
        return None

    def recalibrate(self) -> str:
        """Restart the wrench calibration; the text says what the user must do."""
        self.effort.recalibrate()
        return (f"recalibrating from the next {self.effort.config.calibration_samples} wrench "
                "samples; do not touch the robot")

    # ------------------------------------------------------------------------------ ticks
    def tick(self, now_ns: int, subscribers: int = 0) -> SessionTick:
        """One sample tick at wall time `now_ns` with `subscribers` matched reference
        subscriptions; see the module docstring."""
        events: list[LogEvent] = []
        if self.phase is Phase.PAUSED:
            return SessionTick((), False, ())
        if self.mapping is None and not self._try_start(now_ns, subscribers, events):
            return SessionTick((), False, tuple(events))
        samples, state_due = self._advance(now_ns, events)
        return SessionTick(samples, state_due, tuple(events))

    def _subscribers_settled(self, now_ns: int, subscribers: int) -> bool:
        if self.config.wait_for_subscribers == 0 or self.sequence > 0:
            return True
        if subscribers < self.config.wait_for_subscribers:
            self._matched_since_ns = None
            return False
        if self._matched_since_ns is None:
            self._matched_since_ns = now_ns
        return now_ns - self._matched_since_ns >= self.config.subscribers_settle_s * 1e9

    def _missing(self, subscribers: int) -> str:
        done, needed = self.effort.calibration_progress
        if self.start_pose_base_m is None:
            return "no start pose on /franka/ee_pose"
        if done < needed:
            return f"calibration {done}/{needed} wrench samples"
        return (f"{subscribers} of {self.config.wait_for_subscribers} subscriptions "
                "(wait_for_subscribers) matched /exucobot/reference")

    def _try_start(self, now_ns: int, subscribers: int, events: list[LogEvent]) -> bool:
        done, needed = self.effort.calibration_progress
        settled = self._subscribers_settled(now_ns, subscribers)
        if self.start_pose_base_m is None or done < needed or not settled:
            if self._waiting_since_ns is None:
                self._waiting_since_ns = self._waiting_reported_ns = now_ns
            assert self._waiting_reported_ns is not None
            if now_ns - self._waiting_reported_ns > self.config.start_pose_timeout_s * 1e9:
                self._waiting_reported_ns = now_ns
                waited_s = (now_ns - self._waiting_since_ns) * 1e-9
                events.append(LogEvent(
                    "error", f"still waiting after {waited_s:.0f} s: {self._missing(subscribers)}"))
            return False
        self._waiting_since_ns = self._waiting_reported_ns = None
        cal = self.effort.calibration
        if cal is not None and self.sequence == 0:
            events.append(LogEvent(
                "info", f"wrench calibrated from {cal.sample_count} samples: offset "
                        f"{np.round(cal.offset, 3).tolist()}, deadband threshold "
                        f"{np.round(cal.threshold, 3).tolist()} (N, N·m)"))
        uip = self.model.uip_state()
        self.mapping = MbsBaseMapping.from_start_pose(
            self.start_pose_base_m, uip.position_m, self.model.rotation_base_from_mbs)
        self.pacer.start(self.model.sim_time_s)
        self._last_sample_sim_s = self.model.sim_time_s
        events.append(LogEvent("info", f"start pose {np.round(self.start_pose_base_m, 4).tolist()}"
                                       " m: simulation running"))
        return True

    def _advance(self, now_ns: int,
                 events: list[LogEvent]) -> tuple[tuple[ReferenceSample, ...], bool]:
        assert self.mapping is not None
        wrench = self.effort.take(now_ns)  # every sample since the last tick counts
        self.model.set_wrench(self.mapping.vector_to_mbs(wrench.force_base_n))
        advance = _SampledAdvance(self.model, 1.0 / self.config.sample_rate_hz)
        report = self.pacer.advance(advance)
        if report.behind:
            self.behind_reports += 1
            if not self._rate_limited("behind", now_ns):
                events.append(LogEvent("warn", "simulation behind real time by "
                                               f"{report.lag_s * 1e3:.1f} ms"))
        samples: list[ReferenceSample] = []
        for uip in advance.points:
            duration_s = uip.sim_time_s - self._last_sample_sim_s
            if duration_s <= 0.0:
                continue
            self._last_sample_sim_s = uip.sim_time_s
            motion = self.mapping.motion_to_base(uip.position_m, uip.velocity_m_s,
                                                 uip.acceleration_m_s2)
            self.sequence += 1
            samples.append(ReferenceSample.from_arrays(
                self.sequence, uip.sim_time_s, duration_s, now_ns, motion.position_base_m,
                motion.velocity_base_m_s, motion.acceleration_base_m_s2))
        state_due = bool(samples) and self.state_schedule.due(samples[-1].sim_time_s)
        return tuple(samples), state_due

    def waiting_summary(self) -> str:
        """Why a session that never ran did not (for the exit line)."""
        done, needed = self.effort.calibration_progress
        return (f"start pose received: {self.start_pose_base_m is not None}, calibration "
                f"{done}/{needed}")
