"""The 1 kHz control loop: read commands and samples → Streamer.tick → robot → publish.

One core tick (`_core_tick`) serves both kinds of backend: a stepped one (mock, fr3 —
`tick()` calls it, then `backend.step`) and a callback-driven one (panda — the robot's library
calls `on_robot_tick(state)` every millisecond from inside `backend.run_motion`).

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
from collections.abc import Callable, Sequence
from typing import cast

import numpy as np

from exucobot_bridge.effort.inertia_compensation import InertiaCompensation
from exucobot_bridge.kinematics.joint_rate_map import JointRateMapper
from exucobot_bridge.kinematics.panda_kinematics import PandaKinematics
from exucobot_bridge.kinematics.stop_budget import JointLimitedStop
from exucobot_bridge.loop import loop_layout as L
from exucobot_bridge.loop.loop_config import LoopConfig, envelope_profile, robot_limits
from exucobot_bridge.loop.loop_layout import LoopChannels
from exucobot_bridge.loop.tracking_watchdog import TrackingExceeded, TrackingWatchdog
from exucobot_bridge.loop.user_wrench_playout import UserWrenchPlayout
from exucobot_bridge.robot.backend import (
    CONTROL_PERIOD_NS,
    CallbackRobotBackend,
    MotionCommand,
    RobotBackend,
    RobotError,
    RobotState,
)
from exucobot_bridge.robot.mock_panda import MockPanda
from exucobot_bridge.robot.stop_ramp import stop_ramp
from exucobot_bridge.trajectory.streamer import Streamer
from exucobot_bridge.trajectory.streamer_config import StreamerState, StreamerStats, TickOutput

_ZERO6 = np.zeros(6)
STATS_EVERY_TICKS = 10


class ControlLoop:
    """One robot, one streamer, the shared channels. `run()` until stopped; `tick()` for tests."""

    def __init__(self, config: LoopConfig, backend: RobotBackend | CallbackRobotBackend,
                 channels: LoopChannels,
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
        self._seen_resync = 0.0
        self._resync_pending = False
        self.resyncs = 0
        """Streams the loop re-synchronised to (restarted simulations)."""
        self._stopping = False
        self._finished = False
        self._errors = 0
        self._error_since_ns: int | None = None
        self._overruns = 0
        self._gaps = 0
        self._missed_ticks = 0
        self._robot_step_max_ns = 0
        self._last_robot_ns: int | None = None
        self._period_max_s = 0.0
        self._last_tick_mono: int | None = None
        self._ticks = 0
        self._parent = os.getppid()
        self._last_reason: str | None = None
        self._stats: StreamerStats | None = None
        self._stats_streamer: Streamer | None = None
        self._inertia = InertiaCompensation(config.inertia_compensation)
        self._user_wrench = UserWrenchPlayout(channels.user_wrench, config.user_wrench_delay_s,
                                              config.user_wrench_timeout_s)
        self._callback_driven = isinstance(backend, CallbackRobotBackend)
        self._injected_wrench: np.ndarray | None = None
        self._last_twist = np.zeros(6)  # callback-driven: the last command and its difference
        self._last_accel = np.zeros(6)
        self._fault_ramp: np.ndarray | None = None
        self._fault_ramp_index = 0
        self._watchdog = TrackingWatchdog(config.tracking_error_bound_m)
        self._tracking_fault: TrackingExceeded | None = None
        self._tracking_recover_requested = False
        limits = robot_limits(config)
        self._stop_budget = (JointLimitedStop(PandaKinematics(config.mock.ee_offset_m, limits),
                                              limits, config.stop_joint_margin)
                             if config.stop_joint_margin > 0.0 else None)
        envelope = envelope_profile(config)
        self._caps = (envelope.translation_velocity_m_s, envelope.translation_acceleration_m_s2,
                      envelope.translation_jerk_m_s3)
        self._joint_mapper = (JointRateMapper(PandaKinematics(config.mock.ee_offset_m, limits),
                                              limits, config.joint_limit_margin, self._caps,
                                              horizon_s=config.joint_map_ticks
                                              * CONTROL_PERIOD_NS * 1e-9)
                              if config.joint_limit_margin > 0.0 else None)
        self._map_every = config.joint_map_ticks
        self._previous_q_d: tuple[int, np.ndarray] | None = None
        """(robot time, commanded joints) of the last tick: the joint map measures the robot's
        own share of the joint motion from them."""
        self.state: RobotState = backend.start()
        self._push_t0_ns: int | None = None  # robot time of the first reference sample
        self.streamer = self._new_streamer()
        self._write_state(self.streamer.tick(self.state.time_ns))
        self._ints[L.S_RUNNING] = 1

    # ------------------------------------------------------------------------------------------
    def _new_streamer(self) -> Streamer:
        # samples are admitted against the robot's own limits: one livelier than the envelope
        # is followed within it (over_limit_policy), not dropped
        streamer = Streamer(self.config.streamer, envelope_profile(self.config),
                            start_position_base_m=self.state.position_base_m,
                            admission_profile=robot_limits(self.config),
                            stop_acceleration=None if self._stop_budget is None
                            else self._stop_acceleration)
        if self._joint_mapper is not None:
            self._update_joint_map(streamer)
        return streamer

    def _update_joint_map(self, streamer: Streamer) -> None:
        """The joint limits mapped at the commanded joints (the configuration the robot resolves
        the command at; the measured one lags it by the robot's joint control), for the
        command's velocity."""
        assert self._joint_mapper is not None
        q_rad, time_ns = self.state.commanded_q_rad, self.state.time_ns
        joint_velocity = None
        if self._previous_q_d is not None:  # what the last command did to the joints
            previous_ns, previous_q = self._previous_q_d
            if 0 < time_ns - previous_ns <= 2 * CONTROL_PERIOD_NS:
                joint_velocity = (q_rad - previous_q) * (1e9 / (time_ns - previous_ns))
        joint_map = self._joint_mapper.update(q_rad, self._record[L.S_TWIST:L.S_TWIST + 3],
                                              joint_velocity, time_ns)
        streamer.set_joint_map(joint_map, self._caps)
        # near a position limit the configuration changes what the joints may do quickly:
        # a map every few ticks there (a joint braked on its curve broke its acceleration
        # limit with a map every 10)
        self._map_every = (self.config.joint_map_ticks_near_limits
                           if joint_map.near_position_limits else self.config.joint_map_ticks)

    def _stop_acceleration(self, velocity_base_m_s: Sequence[float],
                           shares: Sequence[float]) -> float:
        """A stop's braking budget at the commanded joints of this tick (streamer callback)."""
        assert self._stop_budget is not None
        return self._stop_budget.acceleration_m_s2(self.state.commanded_q_rad, velocity_base_m_s,
                                                   shares)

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
        if self._callback_driven:
            self._run_callback_driven(max_ticks)
            return
        next_deadline = self._mono_ns()
        paced = self.config.realtime and self.config.backend == "mock"
        catch_up = isinstance(self.backend, MockPanda)
        while not self._finished and (max_ticks is None or self._ticks < max_ticks):
            self.tick()
            if paced:
                next_deadline += CONTROL_PERIOD_NS
                delay_ns = next_deadline - self._mono_ns()
                if delay_ns > 0:
                    self._sleep(delay_ns * 1e-9)
                elif delay_ns <= -CONTROL_PERIOD_NS and catch_up and not self._finished:
                    # Late by whole periods: like a real robot, the mock's clock has advanced
                    # (robot time = elapsed time), the missed periods held the last command.
                    missed = -delay_ns // CONTROL_PERIOD_NS
                    next_deadline += missed * CONTROL_PERIOD_NS
                    self._miss_periods(missed)
                elif delay_ns < -5 * CONTROL_PERIOD_NS:
                    next_deadline = self._mono_ns()  # not a MockPanda: re-synchronise
        self._ints[L.S_FINISHED] = int(self._finished)
        self._ints[L.S_RUNNING] = 0

    def _miss_periods(self, periods: int) -> None:
        """The mock robot lived `periods` control periods without a command."""
        backend = cast("MockPanda", self.backend)
        try:
            self.state = backend.miss_periods(periods)
        except RobotError as exc:
            self._on_robot_error(exc, self.state.time_ns)
            self._write_state(None)

    def tick(self) -> None:
        """One control period of a stepped backend (mock, fr3): core tick → step → publish.
        Never raises (robot errors are published, not propagated)."""
        now_ns = self.state.time_ns
        command = self._core_tick()
        if command is None:
            return  # an internal fault already ended the motion
        twist, out = command
        try:
            self.state = self.backend.step(twist)  # type: ignore[union-attr]
        except RobotError as exc:
            self._on_robot_error(exc, now_ns)
        if out is not None and self._stopping and out.state is StreamerState.STOPPED:
            self.state = self.backend.finish()  # type: ignore[union-attr]
            self._finished = True
        self._write_state(out)

    def on_robot_tick(self, state: RobotState) -> MotionCommand:
        """One control period of a callback-driven backend (panda): the robot hands in the
        state of this tick and gets the command. Never raises."""
        self.state = state
        if self._fault_ramp is not None:  # an internal fault: play the stop ramp out
            return self._next_fault_ramp_command()
        command = self._core_tick()
        if command is None:
            return self._next_fault_ramp_command()
        twist, out = command
        self._last_accel = (twist - self._last_twist) * (1e9 / CONTROL_PERIOD_NS)
        self._last_twist = twist.copy()
        finished = out is not None and self._stopping and out.state is StreamerState.STOPPED
        self._write_state(out)
        return MotionCommand(_ZERO6 if finished else twist, finished)

    def _run_callback_driven(self, max_ticks: int | None) -> None:
        backend = cast("CallbackRobotBackend", self.backend)
        while not self._finished and (max_ticks is None or self._ticks < max_ticks):
            if self.state.error is None and self._stopping:
                self._finished = True  # no motion is running (stopped right after a recovery)
            elif self.state.error is None:
                self._last_twist = np.zeros(6)
                self._last_accel = np.zeros(6)
                try:
                    self.state = backend.run_motion(self.on_robot_tick)
                    self._finished = True  # only the loop ends a motion: a stop or a fault
                except RobotError as exc:
                    self._on_robot_error(exc, self.state.time_ns)
            else:  # between motions (after an error): read, obey recover/stop, publish
                command = self._core_tick()
                out = None if command is None else command[1]
                if not self._finished and self.state.error is not None:
                    self.state = backend.read()
                self._write_state(out)
        self._ints[L.S_FINISHED] = int(self._finished)
        self._ints[L.S_RUNNING] = 0

    def _core_tick(self) -> tuple[np.ndarray, TickOutput | None] | None:
        """The core of one period, shared by both drivers: loop-period statistics, node commands
        (stop, recover), user wrench, new samples into the streamer, the streamer's command for
        this tick's robot time. Returns (twist (6,), streamer output or None after an error), or
        None when the core faulted (the fault is handled: the motion is being ended)."""
        now_mono = self._mono_ns()
        if self._last_tick_mono is not None:
            self._record_period((now_mono - self._last_tick_mono) * 1e-9)
        self._last_tick_mono = now_mono
        self._ticks += 1
        now_ns = self.state.time_ns
        if self._last_robot_ns is not None and self.state.error is None:
            step_ns = now_ns - self._last_robot_ns
            if step_ns > CONTROL_PERIOD_NS:
                self._missed_ticks += step_ns // CONTROL_PERIOD_NS - 1
            if step_ns > self._robot_step_max_ns:
                self._robot_step_max_ns = step_ns
        self._last_robot_ns = now_ns
        self._handle_commands(now_ns)
        self._feed_user_wrench(now_ns)
        if self._ticks % self.config.parent_check_ticks == 0 and os.getppid() != self._parent:
            self.request_stop()
        if self._resync_pending:
            self._resync(now_ns)
        sample = self.ch.ring.pop()
        if sample is not None and self._push_t0_ns is None:
            self._push_t0_ns = now_ns
        while sample is not None:
            try:
                self.streamer.offer(sample, now_ns)
            except Exception as exc:
                self._on_internal_fault(exc)
                return None
            sample = self.ch.ring.pop()
        if self.state.error is not None:
            self._maybe_auto_recover(now_ns)
            return _ZERO6, None
        streamer_config = self.config.streamer
        measured = (self.state.position_base_m if streamer_config.drift_policy == "measured"
                    or streamer_config.lag_compensation else None)
        try:
            if self._joint_mapper is not None:
                if self._ticks % self._map_every == 0:
                    self._update_joint_map(self.streamer)
                q_d = self.state.q_d_rad  # (measured joints lag and are noisy: not those)
                self._previous_q_d = None if q_d is None else (now_ns, q_d)
            out = self.streamer.tick(now_ns, measured)
        except Exception as exc:  # a defect in the core must not leave the robot moving
            self._on_internal_fault(exc)
            return None
        if self._tracking_fault is None:
            exceeded = self._watchdog.check(out.commanded_position_base_m,
                                            self.state.position_base_m, now_ns)
            if exceeded is not None:
                self._on_tracking_exceeded(exceeded)
        elif out.state is StreamerState.STOPPED and not self._stopping:
            self._maybe_recover_tracking(now_ns)
        return out.twist_base, out

    def _resync(self, now_ns: int) -> None:
        """A new reference stream: a streamer of its own, started where the robot is once the
        robot is at rest. A moving robot is first brought to rest by the old streamer (the
        old stream ended: it holds, then ramps); samples that arrive before are dropped (the
        new stream starts at the robot, so it loses nothing it needs). Not while stopping or
        held after a fault: the stop, or the recovery, comes first."""
        if self._stopping or self._tracking_fault is not None or self.state.error is not None:
            self._resync_pending = False
            return
        streamer = self.streamer
        at_rest = streamer.state in (StreamerState.WAITING_FOR_FILL, StreamerState.STOPPED) \
            and not self._command_moving()
        if not at_rest:
            if streamer.state is StreamerState.PLAYING or streamer.state is StreamerState.HOLDING:
                streamer.request_stop(now_ns)  # the old stream is over: ramp to rest now
            while self.ch.ring.pop() is not None:
                pass
            return
        self.streamer = self._new_streamer()
        self._resync_pending = False
        self.resyncs += 1

    def _command_moving(self) -> bool:
        return bool(np.any(self.ch.state.record[L.S_TWIST:L.S_TWIST + 3]))

    def _on_tracking_exceeded(self, exceeded: TrackingExceeded) -> None:
        """The robot is not where the commands took it: ramp to rest within limits (the
        streamer's stop), report it by name, hold until a recovery (like a robot error)."""
        self._tracking_fault = exceeded
        self._tracking_recover_requested = False
        self._errors += 1
        self._error_since_ns = exceeded.time_ns
        self.ch.write_text(last_error=exceeded.describe())
        self.streamer.request_stop(exceeded.time_ns)

    def _maybe_recover_tracking(self, now_ns: int) -> None:
        since = self._error_since_ns
        auto = (self.config.auto_recover and since is not None
                and now_ns - since >= self.config.auto_recover_delay_s * 1e9)
        if self._tracking_recover_requested or auto:
            self.streamer = self._new_streamer()  # anchored where the robot is
            self._tracking_fault = None
            self._tracking_recover_requested = False
            self._error_since_ns = None
            self._watchdog.reset()

    def _next_fault_ramp_command(self) -> MotionCommand:
        ramp = self._fault_ramp
        if ramp is None or self._fault_ramp_index >= len(ramp) - 1:
            self._write_state(None)
            return MotionCommand(_ZERO6, True)
        twist = ramp[self._fault_ramp_index]
        self._fault_ramp_index += 1
        return MotionCommand(twist, False)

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
            elif self._tracking_fault is not None:
                self._tracking_recover_requested = True  # once the stop ramp is at rest
        if self._command[L.C_RESYNC] > self._seen_resync:
            self._seen_resync = self._command[L.C_RESYNC]
            self._resync_pending = True

    def _feed_user_wrench(self, now_ns: int) -> None:
        """The user's push (topic + scripted): into the mock robot, or — for a simulator that
        estimates no external wrench (`franka.simulated_user_wrench`) — subtracted from the
        robot's estimate when it is published (`_injected_wrench`)."""
        inject = self.config.franka.simulated_user_wrench and self.config.backend != "mock"
        if not isinstance(self.backend, MockPanda) and not inject:
            return
        push = self.config.scripted_push
        wrench = self._user_wrench.wrench_at(self._wall_ns())  # zero when none is due
        if push is not None:
            t0 = self._push_t0_ns
            scale = 0.0 if t0 is None else push.force_at((now_ns - t0) * 1e-9)
            scripted = np.array([*push.force_base_n, 0.0, 0.0, 0.0]) * scale
            user = scripted + wrench
        else:
            user = wrench.copy()
        if isinstance(self.backend, MockPanda):
            self.backend.set_user_wrench_base(user)
        else:
            self._injected_wrench = user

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
        if self._callback_driven:  # the robot's callback plays the ramp out, then finishes
            self._fault_ramp = stop_ramp(self._last_twist, self._last_accel,
                                         robot_limits(self.config), CONTROL_PERIOD_NS * 1e-9)
            self._fault_ramp_index = 0
            return
        try:
            self.state = self.backend.finish()  # type: ignore[union-attr]
        except RobotError as robot_exc:  # the stop itself broke a limit: the robot's reflex
            self._error_since_ns = self.state.time_ns  # ended it, and the loop still ends
            if robot_exc.state is not None:
                self.state = robot_exc.state
            self.ch.write_text(last_error=f"internal_fault: {type(exc).__name__}: {exc}; "
                                          f"the stop then ended in {robot_exc}")
        finally:
            self._finished = True
            self._write_state(None)

    def _maybe_auto_recover(self, now_ns: int) -> None:
        if (self.config.auto_recover and self._error_since_ns is not None
                and now_ns - self._error_since_ns >= self.config.auto_recover_delay_s * 1e9):
            self._recover()

    def _recover(self) -> None:
        self.state = self.backend.recover()
        self.state = self.backend.start()  # callback-driven: a read; run() starts the motion
        self.streamer = self._new_streamer()
        self._error_since_ns = None
        self._tracking_fault = None
        self._watchdog.reset()
        self._inertia.reset()

    def _record_period(self, period_s: float) -> None:
        hist = self.ch.period_histogram
        hist[min(int(period_s / L.HIST_BIN_S), L.HIST_BINS - 1)] += 1
        if period_s > 1.5e-3:
            self._overruns += 1
        if period_s >= L.GAP_S:
            self._gaps += 1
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
        wrench = st.wrench_ext_base
        if self._injected_wrench is not None:  # O_F_ext_hat_K = minus the user's push
            wrench = wrench - self._injected_wrench
        self._inertia_out = self._inertia.update(st.time_ns, st.position_base_m, wrench)
        rec[L.S_WRENCH:L.S_WRENCH + 6] = self._inertia_out
        if out is not None:
            rec[L.S_TWIST:L.S_TWIST + 6] = out.twist_base
            rec[L.S_REF_POS:L.S_REF_POS + 3] = out.position_base_m
        else:
            rec[L.S_TWIST:L.S_TWIST + 6] = 0.0
        # every tick's leading words for the node's publishers (loop/tick_history.py); a full
        # ring (no node draining it, or one starved > 2 s) refuses the record, counted
        self.ch.tick_history.push(rec[:L.TICK_WORDS])
        ints[L.S_STATE] = L.STATE_NAMES.index(self.streamer.state.name)
        ints[L.S_FILL], ints[L.S_TARGET] = stats.fill, stats.target_fill
        ints[L.S_UNDERRUNS], ints[L.S_LATE] = stats.underruns, stats.late
        ints[L.S_DUPLICATES], ints[L.S_DROPPED] = stats.duplicates, stats.dropped_overflow
        ints[L.S_REJECTED], ints[L.S_CLAMPS] = stats.rejected, stats.clamps
        ints[L.S_SKIPPED] = stats.skipped
        ints[L.S_EPISODES] = stats.finished_tracking_episodes
        rec[L.S_TIME_OFF_S] = stats.time_off_reference_s
        rec[L.S_FARTHEST_M] = stats.farthest_off_reference_m
        episode = stats.last_tracking_episode
        if episode is not None:
            rec[L.S_EPISODE_S], rec[L.S_EPISODE_MAX_M] = episode.duration_s, episode.max_offset_m
        rec[L.S_DRIFT], rec[L.S_SKEW] = stats.drift_m, stats.skew_factor
        ints[L.S_MODE] = L.mode_code("tracking_error" if self._tracking_fault is not None
                                      and st.error is None else st.robot_mode)
        rec[L.S_SUCCESS] = st.control_command_success_rate
        ints[L.S_ERRORS], ints[L.S_OVERRUNS] = self._errors, self._overruns
        rec[L.S_PERIOD_MAX] = self._period_max_s
        ints[L.S_GAPS] = self._gaps
        ints[L.S_MISSED_TICKS] = self._missed_ticks
        ints[L.S_ROBOT_STEP_MAX_NS] = self._robot_step_max_ns
