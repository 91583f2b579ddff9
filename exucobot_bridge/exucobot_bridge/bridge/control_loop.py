"""The 1 kHz control loop: read commands and samples → Streamer.tick → backend.step → publish.

The published wrench is the robot's estimate minus the inertial reaction of the configured
apparent EE mass at the measured EE acceleration (`LoopConfig.inertia_compensation`), computed
here because only the 1 kHz loop has wrench and acceleration of the same tick.

ROS-free; runs in its own process (loop_process.py) so the rclpy executor cannot starve it, and
in-process in tests. Time comes from the robot: the streamer is ticked with the backend's clock
(`RobotState.time_ns`). With the mock, `realtime=True` paces the ticks to the wall clock.
Never raises out of a tick: robot errors stop the motion, are counted and published by name.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable

import numpy as np

from exucobot_bridge.bridge import loop_layout as L
from exucobot_bridge.bridge.loop_config import LoopConfig, envelope_profile
from exucobot_bridge.bridge.loop_layout import LoopChannels
from exucobot_bridge.effort.inertia_compensation import InertiaCompensation
from exucobot_bridge.robot.backend import CONTROL_PERIOD_NS, RobotBackend, RobotError, RobotState
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.trajectory.streamer import Streamer
from exucobot_bridge.trajectory.streamer_config import StreamerState, StreamerStats, TickOutput

_ZERO6 = np.zeros(6)
STATS_EVERY_TICKS = 10


class ControlLoop:
    """One robot, one streamer, the shared channels. `run()` until stopped; `tick()` for tests."""

    def __init__(self, config: LoopConfig, backend: RobotBackend, channels: LoopChannels,
                 wall_ns: Callable[[], int] = time.time_ns,
                 monotonic_ns: Callable[[], int] = time.monotonic_ns,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.config = config
        self.backend = backend
        self.ch = channels
        self._wall_ns, self._mono_ns, self._sleep = wall_ns, monotonic_ns, sleep
        self._command = np.zeros(L.COMMAND_WORDS)
        self._record = channels.state.record
        self._ints = self._record.view(np.int64)
        self._seen_stop = 0.0
        self._seen_recover = 0.0
        self._stopping = False
        self._finished = False
        self._errors = 0
        self._error_since_ns: int | None = None
        self._overruns = 0
        self._period_max_s = 0.0
        self._last_tick_mono: int | None = None
        self._ticks = 0
        self._parent = os.getppid()
        self._last_reason: str | None = None
        self._stats: StreamerStats | None = None
        self._stats_streamer: Streamer | None = None
        self._inertia = InertiaCompensation(config.inertia_compensation)
        self.state: RobotState = backend.start()
        self._push_t0_ns: int | None = None  # robot time of the first reference sample
        self.streamer = self._new_streamer()
        self._write_state(self.streamer.tick(self.state.time_ns))
        self._ints[L.S_RUNNING] = 1

    # ------------------------------------------------------------------------------------------
    def _new_streamer(self) -> Streamer:
        return Streamer(self.config.streamer, envelope_profile(self.config),
                        start_position_base_m=self.state.position_base_m)

    @property
    def published_wrench_base(self) -> np.ndarray:
        """The wrench (6,) [N, N·m] of the last tick as published: the robot's estimate with the
        configured EE inertia removed (the same array every tick, overwritten)."""
        return self._inertia_out

    @property
    def finished(self) -> bool:
        return self._finished

    def run(self, max_ticks: int | None = None) -> None:
        """Tick until a requested stop completed (or `max_ticks`), then end the motion."""
        next_deadline = self._mono_ns()
        while not self._finished and (max_ticks is None or self._ticks < max_ticks):
            self.tick()
            if self.config.realtime and self.config.backend == "mock":
                next_deadline += CONTROL_PERIOD_NS
                delay_ns = next_deadline - self._mono_ns()
                if delay_ns > 0:
                    self._sleep(delay_ns * 1e-9)
                elif delay_ns < -5 * CONTROL_PERIOD_NS:
                    next_deadline = self._mono_ns()  # far behind: do not burst to catch up
        self._ints[L.S_RUNNING] = 0

    def tick(self) -> None:
        """One control period. Never raises (robot errors are published, not propagated)."""
        now_mono = self._mono_ns()
        if self._last_tick_mono is not None:
            self._record_period((now_mono - self._last_tick_mono) * 1e-9)
        self._last_tick_mono = now_mono
        self._ticks += 1
        now_ns = self.state.time_ns
        self._handle_commands(now_ns)
        self._feed_user_wrench(now_ns)
        sample = self.ch.ring.pop()
        if sample is not None and self._push_t0_ns is None:
            self._push_t0_ns = now_ns
        while sample is not None:
            try:
                self.streamer.offer(sample, now_ns)
            except Exception as exc:
                self._on_internal_fault(exc)
                return
            sample = self.ch.ring.pop()
        if self.state.error is not None:
            out = None
            twist = _ZERO6
            self._maybe_auto_recover(now_ns)
        else:
            measured = (self.state.position_base_m
                        if self.config.streamer.drift_policy == "measured" else None)
            try:
                out = self.streamer.tick(now_ns, measured)
            except Exception as exc:  # a defect in the core must not leave the robot moving
                self._on_internal_fault(exc)
                return
            twist = out.twist_base
        try:
            self.state = self.backend.step(twist)
        except RobotError as exc:
            self._on_robot_error(exc, now_ns)
        if out is not None and self._stopping and out.state is StreamerState.STOPPED:
            self.state = self.backend.finish()
            self._finished = True
        if self._ticks % self.config.parent_check_ticks == 0 and os.getppid() != self._parent:
            self.request_stop()
        self._write_state(out)

    # ------------------------------------------------------------------------------------------
    def request_stop(self) -> None:
        if self._stopping:
            return
        self._stopping = True
        if self.state.error is not None:
            self._finished = True
        else:
            self.streamer.request_stop(self.state.time_ns)

    def _handle_commands(self, now_ns: int) -> None:
        self.ch.command.read_into(self._command)
        if self._command[L.C_STOP] > self._seen_stop:
            self._seen_stop = self._command[L.C_STOP]
            self.request_stop()
        if self._command[L.C_RECOVER] > self._seen_recover:
            self._seen_recover = self._command[L.C_RECOVER]
            if self.state.error is not None:
                self._recover()

    def _feed_user_wrench(self, now_ns: int) -> None:
        if not isinstance(self.backend, MockPanda):
            return
        push = self.config.scripted_push
        wrench = self._command[L.C_WRENCH:L.C_WRENCH + 6]
        age_s = (self._wall_ns() - int(self._command[L.C_WRENCH_WALL_NS])) * 1e-9
        fresh = self._command[L.C_WRENCH_WALL_NS] > 0 and age_s < self.config.user_wrench_timeout_s
        if push is not None:
            t0 = self._push_t0_ns
            scale = 0.0 if t0 is None else push.force_at((now_ns - t0) * 1e-9)
            scripted = np.array([*push.force_base_n, 0.0, 0.0, 0.0]) * scale
            self.backend.set_user_wrench_base(scripted + (wrench if fresh else 0.0))
        else:
            self.backend.set_user_wrench_base(wrench if fresh else _ZERO6)

    def _on_robot_error(self, exc: RobotError, now_ns: int) -> None:
        self._errors += 1
        self._error_since_ns = now_ns
        if exc.state is not None:
            self.state = exc.state
        self.ch.write_text(last_error=str(exc))
        if self._stopping:
            self._finished = True

    def _on_internal_fault(self, exc: Exception) -> None:
        """The trajectory core raised (a defect): decelerate within the limits, end the motion,
        publish the fault by name and stop the loop; only a restart of the bridge resumes."""
        self._errors += 1
        self.ch.write_text(last_error=f"internal_fault: {type(exc).__name__}: {exc}")
        try:
            self.state = self.backend.finish()
        finally:
            self._finished = True
            self._write_state(None)

    def _maybe_auto_recover(self, now_ns: int) -> None:
        if (self.config.auto_recover and self._error_since_ns is not None
                and now_ns - self._error_since_ns >= self.config.auto_recover_delay_s * 1e9):
            self._recover()

    def _recover(self) -> None:
        self.state = self.backend.recover()
        self.state = self.backend.start()
        self.streamer = self._new_streamer()
        self._error_since_ns = None
        self._inertia.reset()

    def _record_period(self, period_s: float) -> None:
        hist = self.ch.period_histogram
        hist[min(int(period_s / L.HIST_BIN_S), L.HIST_BINS - 1)] += 1
        if period_s > 1.5e-3:
            self._overruns += 1
        if period_s > self._period_max_s:
            self._period_max_s = period_s
        self._record[L.S_PERIOD_LAST] = period_s

    def _write_state(self, out: TickOutput | None) -> None:
        st, rec, ints = self.state, self._record, self._ints
        # The statistics snapshot (a frozen dataclass) is rebuilt every STATS_EVERY_TICKS only:
        # the node reads it at its status rate (10 Hz), not at 1 kHz.
        if self._stats is None or self._stats_streamer is not self.streamer \
                or self._ticks % STATS_EVERY_TICKS == 0:
            self._stats, self._stats_streamer = self.streamer.stats, self.streamer
        stats = self._stats
        self.ch.state.begin_write()
        try:
            self._fill_record(st, rec, ints, stats, out)
        finally:
            self.ch.state.end_write()
        if stats.last_reject_reason != self._last_reason:
            self._last_reason = stats.last_reject_reason
            self.ch.write_text(last_reject_reason=self._last_reason or "")

    def _fill_record(self, st: RobotState, rec: np.ndarray, ints: np.ndarray,
                     stats: StreamerStats, out: TickOutput | None) -> None:
        ints[L.S_TICK] = self._ticks
        ints[L.S_ROBOT_TIME_NS] = st.time_ns
        ints[L.S_WALL_TIME_NS] = self._wall_ns()
        rec[L.S_Q:L.S_Q + 7] = st.q_rad
        rec[L.S_DQ:L.S_DQ + 7] = st.dq_rad_s
        rec[L.S_POS:L.S_POS + 3] = st.position_base_m
        rec[L.S_QUAT:L.S_QUAT + 4] = st.orientation_base_xyzw
        self._inertia_out = self._inertia.update(st.time_ns, st.position_base_m,
                                                 st.wrench_ext_base)
        rec[L.S_WRENCH:L.S_WRENCH + 6] = self._inertia_out
        if out is not None:
            rec[L.S_TWIST:L.S_TWIST + 6] = out.twist_base
            rec[L.S_REF_POS:L.S_REF_POS + 3] = out.position_base_m
        else:
            rec[L.S_TWIST:L.S_TWIST + 6] = 0.0
        ints[L.S_STATE] = L.STATE_NAMES.index(self.streamer.state.name)
        ints[L.S_FILL], ints[L.S_TARGET] = stats.fill, stats.target_fill
        ints[L.S_UNDERRUNS], ints[L.S_LATE] = stats.underruns, stats.late
        ints[L.S_DUPLICATES], ints[L.S_DROPPED] = stats.duplicates, stats.dropped_overflow
        ints[L.S_REJECTED], ints[L.S_CLAMPS] = stats.rejected, stats.clamps
        rec[L.S_DRIFT], rec[L.S_SKEW] = stats.drift_m, stats.skew_factor
        ints[L.S_MODE] = L.mode_code(st.robot_mode)
        rec[L.S_SUCCESS] = st.control_command_success_rate
        ints[L.S_ERRORS], ints[L.S_OVERRUNS] = self._errors, self._overruns
        rec[L.S_PERIOD_MAX] = self._period_max_s
