"""The façade the 1 kHz loop calls: samples in (`offer`), one feasible twist out (`tick`).

Data flow per tick: jitter buffer → segment (quintic/cubic, or a Ruckig stop plan) + blend →
optional drift correction → limit guard → command. States:

    WAITING_FOR_FILL --fill reaches target--> PLAYING --segment ends, buffer empty--> HOLDING
    HOLDING --sample arrives--> PLAYING (resume policy)   HOLDING --hold_timeout_s--> RAMPING_DOWN
    RAMPING_DOWN --sample arrives--> PLAYING   RAMPING_DOWN --at rest--> WAITING_FOR_FILL
    any --request_stop--> RAMPING_DOWN --at rest--> STOPPED (final; later samples ignored)

Each state has one handler a tick calls (`_advance_playing`, `_advance_holding`,
`_advance_ramping_down`, `_advance_idle` for WAITING_FOR_FILL and STOPPED); the steps after it
(`_wish_into`, `_with_drift_correction`, `_limit_and_integrate`, `_regulate_fill`) are the
same for every state.

Time is passed in as integer ns of the loop's (robot's) clock. The reference advances by the
elapsed time times the clock-skew factor; the guard judges every command at `tick_s`, as the
robot does. Nothing here raises on bad samples: they are counted with their reason.

Lag recovery (resume_policy 'catch_up'): the playout never lets the delay grow. It starts on a
reference that may already move, resumes after an underrun on schedule, and skips a persistent
excess fill (or a burst beyond the capacity) by jumping ahead in simulation time — each time
with a blend: a Ruckig plan of the offset (commanded or wished state − new reference state) to
zero within `blend_fraction` of the limits, added to the reference until it ends. A late tick
(`now_ns` jumped: the robot held the last command meanwhile) advances the playout by the
elapsed time, integrates the held command and blends from there. The playout delay is so held
at about target_fill sample periods after any stall, underrun or burst (docs/stability.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from exucobot_bridge.kinematics.joint_rate_map import JointRateMap
from exucobot_bridge.trajectory.clock_skew import ArrivalJitter, SkewRegulator
from exucobot_bridge.trajectory.delay_policy import (
    DriftPolicy,
    HoldSegment,
    ResumePolicy,
    RuckigPlanner,
    drift_correction,
)
from exucobot_bridge.trajectory.follower import (
    AxisLimits,
    TimeOptimalFollower,
    WindowedReferenceRange,
    distance_m,
)
from exucobot_bridge.trajectory.jitter_buffer import InsertResult, JitterBuffer
from exucobot_bridge.trajectory.lag_identification import LagEstimator
from exucobot_bridge.trajectory.limit_guard import LimitGuard
from exucobot_bridge.trajectory.limit_profiles import LimitProfile
from exucobot_bridge.trajectory.quintic import Segment, cubic_segment, quintic_segment
from exucobot_bridge.trajectory.reference_sample import ReferenceSample
from exucobot_bridge.trajectory.reference_tracking import ReferenceTracker, TrackingEpisode
from exucobot_bridge.trajectory.streamer_config import (
    StreamerConfig,
    StreamerState,
    StreamerStats,
    TickOutput,
)
from exucobot_bridge.trajectory.validation import SampleValidator, Workspace

__all__ = ["Streamer", "StreamerConfig", "StreamerState", "StreamerStats", "TickOutput"]

WAITING_FOR_FILL = StreamerState.WAITING_FOR_FILL
PLAYING = StreamerState.PLAYING
HOLDING = StreamerState.HOLDING
RAMPING_DOWN = StreamerState.RAMPING_DOWN
STOPPED = StreamerState.STOPPED


# A late tick (the robot held the last command) re-plans the blend from where the robot went
# only when no blend is running or the loop stalled this long, s. Re-planned at every late tick,
# a blend never plays out: with the loop late at most ticks (a non-real-time kernel, no
# niceness, a loaded machine) its offset grows without bound (CHANGELOG: the late-tick blend
# re-plan; test_streamer's late-loop regression test). With drift_policy 'measured' no late tick
# re-plans: the bounded correction brings the position back (a re-plan there also reset the
# blend's position offset to zero and the velocity grew without bound).
_REPLAN_STALL_S = 0.02


_REJOINED_M = 1e-5
"""'rejoin', 'pursue': the command is back on the reference once a blend has played out
without a clamp and left it at most this far from it, m."""
_LATE_WINDOW_NS = 100_000_000
"""'pursue': within this long after a late tick the wish is the reference's own, as 'rejoin'
plays it, ns. The robot held the command through the missed time and judges the next one's
change over one tick: the pursuit, integrating over the missed time, fell behind the velocity
the reference needs and its rejoin blends then started from far off (a loop late at most ticks
commanded 2.3 times the swing's peak speed)."""

FOLLOWER_SHARE = 0.9
"""'follow': share of the joint map's worst-direction norms whose inscribed box (÷ √3 per
axis) the follower plans within: the rest is left to what the map leaves out (the
configuration term at another velocity, the map's age), so that the guard rarely has to
clamp what the follower planned."""

_OFF_M = 1e-3
"""'follow': the command is off the reference (an episode starts) beyond this distance, m."""
_LEAD_BANDWIDTH_HZ = 1.0
"""lag_compensation: the lead follows the identified lag through a critically damped filter
of this natural frequency, Hz (about a second to settle)."""

_BACK_ON_M = 1e-4
_REJOINED_M_S = 1e-3
"""'follow': back on it (the episode over) within _BACK_ON_M (m) and this much of its
velocity, m/s."""

_MIN_PLAN_LIMIT = 1e-3
"""Smallest velocity (m/s) or acceleration (m/s²) limit handed to a Ruckig planner."""


def _state_of(sample: ReferenceSample) -> list[float]:
    return [*sample.position_base_m, *sample.velocity_base_m_s, *sample.acceleration_base_m_s2]


StopAcceleration = Callable[[Sequence[float], Sequence[float]], float]
"""(velocity_base_m_s, per-axis shares) → the norm acceleration budget a stop may brake with
from there, m/s² (kinematics/stop_budget.py, bound to the commanded joints); ≤ 0: none."""


class Streamer:
    """Turns reference samples into one feasible Cartesian twist per tick.

    start_position_base_m: (3,) current end-effector position (m, base frame); the robot is
    assumed at rest. `tick` returns the same `TickOutput` instance every call (overwritten).
    admission_profile: the limits samples are admitted against (default `profile`).
    stop_acceleration: when given, a stop ramp (hold timeout, `request_stop`) brakes with the
    budget it returns for the present configuration instead of `ruckig_fraction` of the
    profile's acceleration -- more where the joints allow it (the guard lets that through for
    the ramp, then narrows back at the jerk limit), less where they do not. None: stops within
    the profile.
    """

    def __init__(
        self,
        config: StreamerConfig,
        profile: LimitProfile,
        start_position_base_m: Sequence[float] | np.ndarray,
        admission_profile: LimitProfile | None = None,
        stop_acceleration: StopAcceleration | None = None,
    ) -> None:
        self.config = config
        self.profile = profile
        c = config
        start = tuple(float(x) for x in start_position_base_m)
        self._catch_up = ResumePolicy(c.resume_policy) is ResumePolicy.CATCH_UP
        # catch_up: the tick enforces `capacity` after the playout has advanced to its time, by
        # skipping with a blend (the samples of a loop stall arrive before the tick that plays
        # them); the buffer itself drops the oldest only beyond twice that.
        self._buffer = JitterBuffer(2 * c.capacity if self._catch_up else c.capacity)
        self._validator = SampleValidator(
            profile if admission_profile is None else admission_profile,
            Workspace(
                c.workspace_box_min_base_m,
                c.workspace_box_max_base_m,
                c.workspace_center_base_m,
                c.workspace_radius_m,
            ),
            c.max_duration_s,
            start,  # type: ignore[arg-type]
            c.start_tolerance_m,
            limit_factor=c.admission_factor,
        )
        self._guard = LimitGuard(profile, c.tick_s, c.limit_scale)
        self._follow = c.over_limit_policy == "follow"
        self._pursue = c.over_limit_policy == "pursue"
        self._rejoin = c.over_limit_policy == "rejoin" or self._pursue
        s = c.limit_scale
        self._follower = TimeOptimalFollower(c.tick_s, AxisLimits(
            (profile.translation_velocity_m_s * s,) * 3,
            (profile.translation_acceleration_m_s2 * s,) * 3,
            (profile.translation_jerk_m_s3 * s,) * 3))
        self._range = WindowedReferenceRange(start, c.range_window_s, c.tick_s)
        self._follow_position = list(start)  # the follower's: the commands' integral less the
        # drift correction's (drift_policy 'measured'), so that the two do not undo each other
        self._resync_follower = True  # the follower plans on from the command next tick
        self._lag = LagEstimator(c.default_lag_s, tick_s=c.tick_s)
        self._lead_s = 0.0  # lag_compensation: how far ahead of the playout time it plays, s
        self._lead_rate = 0.0  # and how fast that changes, s/s
        omega = math.tau * c.pursuit_bandwidth_hz  # critically damped: kp = ω², kd = 2ω
        self._pursuit_gains = (omega * omega, 2.0 * omega)
        self._last_late_ns = -_LATE_WINDOW_NS  # 'pursue': the last late tick
        self._pursuit_speed_m_s = math.inf  # 'pursue': the joint map's worst-direction speed
        self._off_since_ns: int | None = None  # 'rejoin', 'pursue': this episode's first clamp
        self._off_max_m = 0.0
        self._rejoining = False  # 'rejoin': the blend back onto the reference is playing
        self._episodes = 0
        self._last_episode: TrackingEpisode | None = None
        self._finished_episodes = 0  # either policy: episodes over, time off in all, farthest
        self._time_off_s = 0.0
        self._farthest_m = 0.0
        self._noted_episode: TrackingEpisode | None = None
        self._tracker = (ReferenceTracker(profile, c.tick_s, c.tracking_fraction)
                         if c.over_limit_policy == "track" else None)
        self._planner = RuckigPlanner(profile, c.ruckig_fraction)
        self._stop_acceleration = stop_acceleration
        self._guard_widened = False
        self._last_stop_budget = 0.0  # m/s², of the last widened stop
        self._last_stop_planned = (0.0, 0.0)  # m/s², m/s³: the last stop ramp's plan
        self._blender = RuckigPlanner(profile, c.blend_fraction)
        self._blend: Segment | None = None
        self._blend_t_s = 0.0
        self._blend_out = [0.0] * 12
        self._window_min = math.inf
        self._window_t_s = 0.0
        self._window_s = c.skip_window_s
        self._skips = c.skip_window_s > 0.0 and self._catch_up
        self._skipped = 0
        self._skew = SkewRegulator(c.skew_bound, c.skew_gain_per_s,
                                   integral_gain_per_s2=c.skew_integral_gain_per_s2)
        self._jitter = ArrivalJitter()
        self._make = quintic_segment if c.interpolation == "quintic" else cubic_segment
        self._measured_drift = DriftPolicy(c.drift_policy) is DriftPolicy.MEASURED
        self._out = TickOutput()
        self._ref = [0.0] * 12  # reference p, v, a, j of this tick
        self._ref[0:3] = start
        self._path = list(start)  # the samples' path at the playout time, no blend
        self._cmd_position = list(start)
        self._state = WAITING_FOR_FILL
        self._advance = {  # each state's handler: how a tick advances it
            WAITING_FOR_FILL: self._advance_idle,
            PLAYING: self._advance_playing,
            HOLDING: self._advance_holding,
            RAMPING_DOWN: self._advance_ramping_down,
            STOPPED: self._advance_idle,
        }
        self._segment: Segment = HoldSegment(start, (0.0, 0.0, 0.0), math.inf)
        self._segment_t_s = 0.0
        self._end_state: list[float] = [*start, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        self._end_sequence: int | None = None
        self._end_sim_time_s = 0.0
        self._overdue_s = 0.0  # time since the last segment ended, during HOLDING/RAMPING_DOWN
        self._stop_requested = False
        self._last_now_ns: int | None = None
        self._target_fill = c.target_fill
        self._mean_duration_s = 0.0
        self._drift_m = 0.0
        # the drift correction added to last tick's command (drift_policy 'measured'): it is
        # recomputed every tick, so what the playout wished is the command without it
        self._correction = [0.0, 0.0, 0.0]
        self._underruns = self._rejected = self._catch_ups = self._gaps = self._ignored = 0
        self._last_reason: str | None = None
        self._by_reason: dict[str, int] = {}

    # ---------------------------------------------------------------- producer side (consumer)
    def offer(self, sample: ReferenceSample, now_ns: int) -> None:
        """Admit `sample` (arrived at `now_ns`) into the jitter buffer, or count why not."""
        if self._stop_requested:
            self._ignored += 1
            return
        reason = self._validator.check(sample)
        if reason is not None:
            self._rejected += 1
            self._last_reason = f"sequence {sample.sequence}: {reason.value}"
            self._by_reason[reason.name] = self._by_reason.get(reason.name, 0) + 1
            return
        if self._buffer.insert(sample) in (InsertResult.DUPLICATE, InsertResult.LATE):
            return
        self._jitter.observe(now_ns, sample.duration_s)
        m = self._mean_duration_s
        self._mean_duration_s = (
            sample.duration_s if m == 0.0 else m + 0.05 * (sample.duration_s - m)
        )
        self._window_s = max(self.config.skip_window_s, 5.0 * self._mean_duration_s)
        if self.config.adapt_target_fill:
            c = self.config
            self._target_fill = self._jitter.target_fill(
                self._mean_duration_s, c.min_target_fill, c.max_target_fill
            )

    def request_stop(self, now_ns: int) -> None:
        """Ramp to zero velocity (jerk-limited); then STOPPED. Later samples are ignored."""
        self._stop_requested = True
        self._buffer.clear()
        if self._state in (WAITING_FOR_FILL, STOPPED) and not any(self._guard.command):
            self._state = STOPPED
            return
        self._start_ramp()

    def set_joint_map(self, joint_map: JointRateMap,
                      caps: tuple[float, float, float]) -> None:
        """Play within the joint limits of `joint_map` (the commanded configuration) and the
        Cartesian translation `caps` (m/s, m/s², m/s³) from the next tick on, instead of the
        profile's fixed box: the guard judges every command in joint space, blends and stop
        ramps plan within the map's worst-direction norms, the pursuit of an over-limit
        reference within its per-axis bounds."""
        self._guard.set_joint_map(joint_map, caps)
        # Ruckig needs positive limits; where the configuration term leaves no room the guard
        # brakes whatever is planned
        v = max(joint_map.velocity_m_s, _MIN_PLAN_LIMIT)
        a = max(joint_map.acceleration_m_s2, _MIN_PLAN_LIMIT)
        self._planner.set_limits(v, a, joint_map.jerk_m_s3)
        self._pursuit_speed_m_s = joint_map.velocity_m_s
        # a box inside the worst-direction norm ball: whatever the axes do together, the
        # follower's plan stays within the norms no joint turns into more than its room
        box = FOLLOWER_SHARE / math.sqrt(3.0)
        v_box, a_box = joint_map.velocity_m_s * box, joint_map.acceleration_m_s2 * box
        j_box = joint_map.jerk_m_s3 * box
        self._follower.set_limits(AxisLimits((v_box,) * 3, (a_box,) * 3, (j_box,) * 3))
        self._blender.set_limits(v, a, joint_map.jerk_m_s3)
        if self._tracker is not None:
            self._tracker.set_axis_limits(
                [max(x, _MIN_PLAN_LIMIT) for x in joint_map.axis_velocity_m_s],
                [max(x, _MIN_PLAN_LIMIT) for x in joint_map.axis_acceleration_m_s2],
                joint_map.jerk_m_s3)

    # ---------------------------------------------------------------- the 1 kHz tick
    def tick(self, now_ns: int, measured_position_base_m: np.ndarray | None = None) -> TickOutput:
        """Advance to `now_ns` and return the command for this tick (never raises on data).

        One tick: account for a late loop, advance the present state (its handler may change
        state), start the playout once the fill is reached, then wish (reference + blend),
        correct drift, limit and integrate the command, regulate the fill while playing."""
        dt_s = self._elapsed_s(now_ns)
        missed = dt_s > 1.5 * self.config.tick_s  # the loop was late: the robot held the command
        if missed:
            self._resync_follower = True  # the robot held the command: plan on from there
            self._last_late_ns = now_ns
            self._integrate_held_command(dt_s - self.config.tick_s)
        self._advance[self._state](dt_s, missed)
        if self._state is WAITING_FOR_FILL and len(self._buffer) >= self._target_fill:
            self._start_playout()
        state = self._state
        if self._guard_widened and state is not RAMPING_DOWN:
            self._guard_widened = not self._guard.narrow_translation_acceleration()
        self._update_lead()
        vx, vy, vz = self._wish_into(self._ref, state)
        following = self._follow and (state is PLAYING or state is HOLDING)
        if following:
            vx, vy, vz = self._follower_wish()
        self._resync_follower = not following
        if (self._pursue and state is PLAYING and self._off_since_ns is not None
                and not self._rejoining and now_ns - self._last_late_ns >= _LATE_WINDOW_NS):
            vx, vy, vz = self._pursuit_wish(dt_s)
        tracker = self._tracker
        if tracker is not None and tracker.active:
            if state is PLAYING:
                vx, vy, vz = tracker.wish(now_ns, self._last_command_state(), self._ref)
            else:
                tracker.stop(now_ns)  # a hold, ramp or stop takes over from here
        if measured_position_base_m is not None:
            self._lag.update(self._cmd_position, self._guard.command, measured_position_base_m)
        vx, vy, vz = self._with_drift_correction(state, measured_position_base_m, vx, vy, vz)
        clamped = self._limit_and_integrate(vx, vy, vz)
        if clamped and tracker is not None and state is PLAYING and not tracker.active:
            tracker.start(now_ns)
        self._integrate_follow_position()
        if clamped:
            self._resync_follower = True
        if following:
            self._follow_episode(now_ns)
        elif self._follow and self._off_since_ns is not None:
            self._end_follow_episode(now_ns)  # a hold timed out or a stop: no longer following
        if self._rejoin and state is PLAYING:
            self._rejoin_after_clamps(clamped, now_ns)
        elif tracker is not None and tracker.last_episode is not self._noted_episode:
            self._note_episode(tracker.last_episode)
        if state is PLAYING:
            self._regulate_fill(dt_s)
        return self._output(now_ns, state, clamped)

    # ---------------------------------------------------------------- the tick's steps
    def _elapsed_s(self, now_ns: int) -> float:
        """Time since the last tick (one tick period on the first), clipped to [0, 1] s."""
        last = self._last_now_ns
        self._last_now_ns = now_ns
        return self.config.tick_s if last is None else min(max((now_ns - last) * 1e-9, 0.0), 1.0)

    def _integrate_held_command(self, held_s: float) -> None:
        """The robot held the last command for `held_s` more: it went that much further."""
        cmd, p = self._guard.command, self._cmd_position
        p[0] += cmd[0] * held_s
        p[1] += cmd[1] * held_s
        p[2] += cmd[2] * held_s
        if self._follow:
            v, f = self._wished_velocity(), self._follow_position
            f[0] += v[0] * held_s
            f[1] += v[1] * held_s
            f[2] += v[2] * held_s

    def _integrate_follow_position(self) -> None:
        """'follow': the follower's position, the integral of the wished velocities (no other
        policy reads it: nothing to do for them at 1 kHz)."""
        if not self._follow:
            return
        v, f, tick_s = self._wished_velocity(), self._follow_position, self.config.tick_s
        f[0] += v[0] * tick_s
        f[1] += v[1] * tick_s
        f[2] += v[2] * tick_s

    def _follower_wish(self) -> tuple[float, float, float]:
        """'follow': the velocity that takes the command to the follower's next position
        (trajectory/follower.py) towards this tick's reference, within the reference's range.
        The follower plans on from its own state while the guard passes its commands; from
        the command (its position less the drift correction's integral, the wished velocity,
        the guard's acceleration) when the guard clamped or it was not following."""
        ref = self._ref
        self._range.include(ref)
        follower, f = self._follower, self._follow_position
        if self._resync_follower:
            a = self._guard.acceleration
            follower.reset([*f, *self._wished_velocity(), a[0], a[1], a[2]])
        nxt = follower.step(ref, self._range)
        inv = 1.0 / self.config.tick_s
        return (nxt[0] - f[0]) * inv, (nxt[1] - f[1]) * inv, (nxt[2] - f[2]) * inv

    def _follow_episode(self, now_ns: int) -> None:
        """'follow': the command is off the reference while the commanded position is more
        than `_OFF_M` from the samples' path; the episode ends once it is back within
        `_BACK_ON_M` with the reference's velocity (within `_REJOINED_M_S`). Its offset is
        the commanded position's distance from that path."""
        off = distance_m(self._follow_position, self._path)
        if self._off_since_ns is None:
            if off <= _OFF_M:
                return
            self._off_since_ns, self._off_max_m = now_ns, off
            self._episodes += 1
            return
        self._off_max_m = max(self._off_max_m, off)
        v, r = self._wished_velocity(), self._ref
        if off <= _BACK_ON_M and distance_m(v, r[3:6]) <= _REJOINED_M_S:
            self._end_follow_episode(now_ns)

    def _end_follow_episode(self, now_ns: int) -> None:
        start = self._off_since_ns
        assert start is not None
        self._off_since_ns = None
        self._last_episode = TrackingEpisode(start, (now_ns - start) * 1e-9, self._off_max_m)
        self._note_episode(self._last_episode)

    def _advance_idle(self, dt_s: float, missed: bool) -> None:
        """WAITING_FOR_FILL and STOPPED: nothing advances (the fill check follows)."""

    def _advance_playing(self, dt_s: float, missed: bool) -> None:
        """Play on along the segments (the reference at the skew-regulated rate); with
        catch_up, skip a burst beyond the capacity, or re-plan the blend after a late tick."""
        self._segment_t_s += dt_s * self._skew.factor
        self._blend_t_s += dt_s
        self._advance_segments()  # may underrun into HOLDING
        if not self._catch_up or self._state is not PLAYING:
            return
        excess = len(self._buffer) - self.config.capacity
        if excess > 0:  # a burst beyond the capacity: skip the oldest, blended
            self._jump(excess * self._mean_duration_s, missed)
        elif missed and not self._measured_drift and (
                self._blend is None or dt_s > _REPLAN_STALL_S):
            self._plan_blend(self._commanded_state())  # from where the robot went

    def _advance_holding(self, dt_s: float, missed: bool) -> None:
        """Hold the last velocity: resume on a sample, ramp down after hold_timeout_s."""
        self._overdue_s += dt_s
        self._segment_t_s += dt_s
        if len(self._buffer) and not self._stop_requested:
            self._resume()
        elif self._overdue_s >= self.config.hold_timeout_s:
            self._start_ramp()

    def _advance_ramping_down(self, dt_s: float, missed: bool) -> None:
        """Ramp to rest: resume on a sample; at rest wait for a fill again (or stop)."""
        self._overdue_s += dt_s
        self._segment_t_s += dt_s
        if len(self._buffer) and not self._stop_requested:
            self._resume()
        elif self._segment_t_s >= self._segment.duration_s:
            self._state = STOPPED if self._stop_requested else WAITING_FOR_FILL

    def _wish_into(self, ref: list[float], state: StreamerState) -> tuple[float, float, float]:
        """Write this tick's reference (p, v, a, j; blend included) into `ref`; return the
        wished velocity. Waiting or stopped, the reference is the commanded position at rest."""
        if state is WAITING_FOR_FILL or state is STOPPED:
            ref[0:3] = self._cmd_position
            ref[3:12] = [0.0] * 9
            self._path[:] = self._cmd_position
            return 0.0, 0.0, 0.0
        self._reference_into(ref)
        self._path[:] = ref[0:3]
        if self._blend is not None:
            self._add_blend(ref)
        return ref[3], ref[4], ref[5]

    def _with_drift_correction(self, state: StreamerState, measured_position_base_m:
                               np.ndarray | None, vx: float, vy: float,
                               vz: float) -> tuple[float, float, float]:
        """Record the drift (reference − measured, or − commanded position); with
        drift_policy 'measured', add the bounded correction while playing or holding."""
        ref = self._ref
        est = self._cmd_position if measured_position_base_m is None else measured_position_base_m
        ex, ey, ez = ref[0] - est[0], ref[1] - est[1], ref[2] - est[2]
        self._drift_m = math.sqrt(ex * ex + ey * ey + ez * ez)
        corr = self._correction
        if self._measured_drift and (state is PLAYING or state is HOLDING):
            c = self.config
            cx, cy, cz = drift_correction(ref, est, c.drift_gain_per_s, c.max_drift_correction_m_s)
            corr[0], corr[1], corr[2] = cx, cy, cz
            return vx + cx, vy + cy, vz + cz
        if corr[0] or corr[1] or corr[2]:
            corr[0] = corr[1] = corr[2] = 0.0
        return vx, vy, vz

    def _limit_and_integrate(self, vx: float, vy: float, vz: float) -> bool:
        """The guard's feasible command for the wish; its integral is the commanded
        position. True if the guard clamped."""
        guard = self._guard
        clamped = guard.limit(vx, vy, vz)
        cmd, p, tick_s = guard.command, self._cmd_position, self.config.tick_s
        p[0] += cmd[0] * tick_s
        p[1] += cmd[1] * tick_s
        p[2] += cmd[2] * tick_s
        return clamped

    def _pursuit_wish(self, dt_s: float) -> tuple[float, float, float]:
        """'pursue', while the guard clamps: the next velocity of a critically damped pursuit
        of this tick's reference (p_ref, v_ref, a_ref in `_ref`; the command that follows it
        exactly ends this tick at p_ref with v_ref) from the command (position p, velocity v
        without the drift correction), `dt_s` after the last tick: v + dt·(a_ref + kp·e_p +
        kd·e_v), e_p = p_ref − (p + v·tick), e_v = v_ref − (v + a_ref·dt), both 0 on the
        reference. The guard keeps it within the limits. Played instead of the clamped
        reference velocity, the command gives up the amplitude the limits cannot render rather
        than chasing it at full acceleration into an overshoot at every reversal. Its speed is
        at most the joint map's worst-direction speed (`JointRateMap.velocity_m_s`)."""
        r, p, v = self._ref, self._cmd_position, self._wished_velocity()
        kp, kd = self._pursuit_gains
        tick = self.config.tick_s
        w = [v[i] + dt_s * (r[6 + i] + kp * (r[i] - p[i] - v[i] * tick)
                            + kd * (r[3 + i] - v[i] - r[6 + i] * dt_s)) for i in range(3)]
        # no faster than the joints allow in any direction: chasing a reference out of reach
        # at the speed one direction allows drove the arm into configurations where no command
        # kept every joint (several at a position limit, the configuration term growing with
        # the square of the speed)
        cap = self._pursuit_speed_m_s
        n = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        if n > cap:
            w = [x * cap / n for x in w]
        return w[0], w[1], w[2]

    def _rejoin_after_clamps(self, clamped: bool, now_ns: int) -> None:
        """'rejoin', 'pursue': while the guard clamps, the command is off the reference (how
        far, how long: the episode; 'pursue' wishes the pursuit meanwhile); on the first tick
        it does not, blend from the command onto the reference (a Ruckig plan of the offset to
        zero, as after a skip). The episode is over once that blend has played out without a
        clamp: the command is back on the reference. A clamp on the way back continues the
        same episode."""
        running = self._off_since_ns is not None
        if clamped:
            if not running:
                self._off_since_ns, self._off_max_m = now_ns, 0.0
                self._episodes += 1
            self._rejoining = False
        elif not running:
            return
        # how far from the samples' path, not from the path plus a blend onto it: the blend
        # is where the command goes, not where the model was
        self._off_max_m = max(self._off_max_m, math.dist(self._cmd_position, self._path))
        if clamped:
            return
        if not self._rejoining:
            self._rejoining = True
            self._plan_blend(self._commanded_state())
            if self._blend is not None:
                return
        elif self._blend is not None:
            return
        elif math.dist(self._cmd_position, self._ref[0:3]) > _REJOINED_M:
            # the blend played out, but the guard smoothed the acceleration step it began
            # with (or the joint stage held it back a few ticks): blend the rest out too
            self._plan_blend(self._commanded_state())
            if self._blend is not None:
                return
        start = self._off_since_ns
        assert start is not None
        self._off_since_ns, self._rejoining = None, False
        self._last_episode = TrackingEpisode(start, (now_ns - start) * 1e-9, self._off_max_m)
        self._note_episode(self._last_episode)

    def _note_episode(self, episode: TrackingEpisode | None) -> None:
        """Count a finished episode into the totals a reader can take differences of."""
        self._noted_episode = episode
        if episode is None:
            return
        self._finished_episodes += 1
        self._time_off_s += episode.duration_s
        self._farthest_m = max(self._farthest_m, episode.max_offset_m)

    def _regulate_fill(self, dt_s: float) -> None:
        """While playing: regulate the playout rate on the fill (buffered + rest of the
        segment) and, with skip windows, skip a persistent excess."""
        c = self.config
        d = self._segment.duration_s
        fill = len(self._buffer) + (max(0.0, 1.0 - self._segment_t_s / d) if d > 0.0 else 0.0)
        self._skew.update(fill, self._target_fill - 0.5, self._mean_duration_s, dt_s)
        if not self._skips:
            return
        if fill < self._target_fill - 1 + c.skip_threshold:  # no excess: start over
            self._window_min, self._window_t_s = math.inf, 0.0
            return
        if fill < self._window_min:  # an excess: how long, and its lowest value
            self._window_min = fill
        # one observation stands for at most one sample period: a stalled loop's single late
        # tick would otherwise close a whole window on one point of the fill's sawtooth and
        # skip an excess that never persisted (a sample below target − 1 on average after)
        self._window_t_s += min(dt_s, self._mean_duration_s)
        if self._window_t_s >= self._window_s:
            self._skip_excess()

    def _output(self, now_ns: int, state: StreamerState, clamped: bool) -> TickOutput:
        out, ref = self._out, self._ref
        out.twist_base[:] = self._guard.command
        out.position_base_m[:] = ref[0:3]
        out.velocity_base_m_s[:] = ref[3:6]
        out.acceleration_base_m_s2[:] = ref[6:9]
        out.jerk_base_m_s3[:] = ref[9:12]
        out.commanded_position_base_m[:] = self._cmd_position
        out.path_position_base_m[:] = self._path
        out.state = state
        out.clamped = clamped
        out.now_ns = now_ns
        return out

    # ---------------------------------------------------------------- transitions
    def _span_s(self, sample: ReferenceSample) -> float:
        """Segment length up to `sample`; spans lost sequences (sim-time difference)."""
        duration = sample.duration_s
        last = self._end_sequence
        if last is not None and sample.sequence > last + 1:
            self._gaps += 1
            span = sample.sim_time_s - self._end_sim_time_s
            gap = sample.sequence - last
            duration = span if duration < span <= duration * gap * 1.5 else duration * gap
        self._end_sequence = sample.sequence
        self._end_sim_time_s = sample.sim_time_s
        return duration

    def _segment_to(self, sample: ReferenceSample, start: list[float]) -> Segment:
        return self._make(start, _state_of(sample), self._span_s(sample))

    def _advance_segments(self) -> None:
        while self._segment_t_s >= self._segment.duration_s:
            sample = self._buffer.pop()
            overdue = self._segment_t_s - self._segment.duration_s
            if sample is None:
                self._underruns += 1
                self._state = HOLDING
                end = self._cmd_position if self._blend is not None else self._end_state
                self._blend = None  # the hold extrapolates the command, blend included
                self._segment = HoldSegment(end[0:3], self._wished_velocity(), math.inf)
                self._segment_t_s = self._overdue_s = overdue
                return
            start = self._end_state
            self._segment = self._segment_to(sample, start)
            self._end_state = _state_of(sample)
            self._segment_t_s = overdue

    def _start_playout(self) -> None:
        buffer = self._buffer
        if self._follow:
            self._range.reset(self._follow_position)
        self._end_sequence = None
        self._state = PLAYING
        self._skew.reset(float(self._target_fill), playout_start=True)
        self._window_min, self._window_t_s = math.inf, 0.0
        if not self._catch_up:
            sample = buffer.pop()
            assert sample is not None
            start = [*self._cmd_position, *self._guard.command[0:3], 0.0, 0.0, 0.0]
            self._segment = self._segment_to(sample, start)
            self._end_state = _state_of(sample)
            self._segment_t_s = 0.0
            return
        while len(buffer) > self._target_fill:  # a burst while waiting: keep the newest
            buffer.pop()
            self._skipped += 1
        sample = buffer.pop()
        assert sample is not None
        # The reference reaches the first sample one span from now (the delay of the target
        # fill), coming from its state extrapolated back; the robot, at rest, blends onto it.
        end = _state_of(sample)
        d = self._span_s(sample)
        back = [end[i] - d * (end[3 + i] - 0.5 * d * end[6 + i]) for i in range(3)]
        back += [end[3 + i] - d * end[6 + i] for i in range(3)] + end[6:9]
        self._segment = self._make(back, end, d)
        self._end_state = end
        self._segment_t_s = 0.0
        self._plan_blend(self._commanded_state())

    def _wished_velocity(self) -> list[float]:
        """Last tick's command without its drift correction (m/s): what the playout asked for.
        Blends and holds continue this, never the correction: it is recomputed every tick,
        and carried into a blend's or a hold's velocity it would count twice."""
        v, k = self._guard.command, self._correction
        return [v[0] - k[0], v[1] - k[1], v[2] - k[2]]

    def _last_command_state(self) -> list[float]:
        """Where the last command left the robot: position (its integral, at this tick), the
        last wished velocity and its backward-Euler acceleration, as the robot judges them."""
        return [*self._cmd_position, *self._wished_velocity(), *self._guard.acceleration[0:3]]

    def _commanded_state(self) -> list[float]:
        """The command continued to this tick, without its drift correction: position
        (integral of the commands, already at this tick), the last velocity advanced by its
        acceleration, that acceleration."""
        v, a, dt = self._wished_velocity(), self._guard.acceleration, self.config.tick_s
        return [*self._cmd_position, v[0] + a[0] * dt, v[1] + a[1] * dt, v[2] + a[2] * dt,
                a[0], a[1], a[2]]  # fmt: skip

    def _reference_into(self, out: list[float]) -> None:
        """The reference at the present segment time (its derivatives are not scaled by the
        skew factor: within ±skew_bound the guard would see the factor's steps as jerk);
        with lag_compensation, while playing, `_lead_s` further along the buffered samples."""
        lead = self._lead_s
        if lead <= 0.0 or self._state is not PLAYING:
            self._segment.evaluate_into(self._segment_t_s, out)
            return
        t = self._segment_t_s + lead
        segment = self._segment
        if t > segment.duration_s:  # beyond this segment: along the samples buffered next
            start, sim_time_s = self._end_state, self._end_sim_time_s
            for sample in self._buffer.upcoming():
                t -= segment.duration_s
                # a sample still missing (late, lost) is spanned by its simulation time, as
                # the playout will span it if it does not come
                span = sample.sim_time_s - sim_time_s
                if not 0.0 < span <= self.config.max_duration_s:
                    span = sample.duration_s
                segment = self._make(start, _state_of(sample), span)
                start, sim_time_s = _state_of(sample), sample.sim_time_s
                if t <= segment.duration_s:
                    break
            t = min(t, segment.duration_s)  # no further than the last buffered sample
        segment.evaluate_into(t, out)
        # the reference played at t + lead(t) moves at v (1 + lead'): a lead that grows adds
        # its rate times v, or the command's position would fall behind by v × the lead
        scale = 1.0 + self._lead_rate
        out[3], out[4], out[5] = out[3] * scale, out[4] * scale, out[5] * scale

    def _update_lead(self) -> None:
        """lag_compensation: lead by the robot's lag (the stated default until it is
        identified; only while the measured position comes in), at most what the target fill
        keeps buffered beyond the segment being played ((target − 1) sample periods, so that
        the lead stays constant as the fill runs its sawtooth). The lead follows that goal
        through a critically damped second-order filter (`_LEAD_BANDWIDTH_HZ`): its rate,
        which adds the lead's rate times the reference's velocity to the command, starts
        from zero, so leading never steps the command."""
        if not self.config.lag_compensation:
            return
        lag = self._lag
        buffered = max(0.0, (self._target_fill - 1) * self._mean_duration_s)
        # fed the measured position, it leads from the start by the stated default and moves
        # to the identified lag (a robot like the mock: no change of the delay mid-motion);
        # never fed (no measured position), it does not lead
        goal = min(lag.lag_s, buffered) if lag.fed else 0.0
        omega, dt = math.tau * _LEAD_BANDWIDTH_HZ, self.config.tick_s
        rate = self._lead_rate + dt * (omega * omega * (goal - self._lead_s)
                                       - 2.0 * omega * self._lead_rate)
        self._lead_rate = rate
        self._lead_s = min(max(self._lead_s + dt * rate, 0.0), buffered)

    def _wish_state(self) -> list[float]:
        """What this tick wished (reference plus blend), 9 floats."""
        w = [0.0] * 12
        self._reference_into(w)
        if self._blend is not None:
            self._add_blend(w)
        return w[0:9]

    def _plan_blend(self, wish: list[float]) -> None:
        """Blend from state `wish` onto the reference at the present segment time ('follow':
        none, the follower takes the command onto the reference within the limits)."""
        if self._follow:
            self._blend = None
            return
        ref = [0.0] * 12
        self._reference_into(ref)
        offset = [wish[i] - ref[i] for i in range(9)]
        if self._measured_drift:  # the bounded correction towards the measured position owns
            offset[0:3] = [0.0, 0.0, 0.0]  # the position (the commands' integral includes it)
        self._blend = self._blender.offset_to_zero(offset)
        self._blend_t_s = 0.0
        if self._blend is not None:
            self._catch_ups += 1

    def _add_blend(self, ref: list[float]) -> None:
        blend = self._blend
        assert blend is not None
        b = self._blend_out
        blend.evaluate_into(self._blend_t_s, b)
        for i in range(12):
            ref[i] += b[i]
        if self._blend_t_s >= blend.duration_s:
            self._blend = None

    def _advance_capped(self, delta_s: float) -> None:
        """Move the playout `delta_s` ahead in simulation time along the buffered samples, but
        never so far that the fill (buffered + rest of the segment) drops below target − 1."""
        buffer = self._buffer
        t = self._segment_t_s + delta_s
        keep = self._target_fill - 1
        while t >= self._segment.duration_s and len(buffer) > keep:
            t -= self._segment.duration_s
            sample = buffer.pop()
            assert sample is not None
            self._segment = self._segment_to(sample, self._end_state)
            self._end_state = _state_of(sample)
            self._skipped += 1
        d = self._segment.duration_s
        self._segment_t_s = max(0.0, min(t, d * (len(buffer) + 1 - keep)))

    def _jump(self, delta_s: float, from_command: bool = False) -> None:
        """Skip `delta_s` of simulation time (oldest samples first) and blend onto it, from
        what the reference and blend wished, or (`from_command`) from the commanded state."""
        wish = self._commanded_state() if from_command else self._wish_state()
        self._advance_capped(delta_s)
        self._skew.reset(self._target_fill - 0.5)  # the filter still remembers the excess
        self._plan_blend(wish)

    def _skip_excess(self) -> None:
        """The fill stayed `skip_threshold` above target − 1 for a whole window: skip its
        lowest excess (oldest samples first)."""
        excess = self._window_min - (self._target_fill - 1)
        self._window_min, self._window_t_s = math.inf, 0.0
        if excess >= self.config.skip_threshold:
            self._jump(excess * self._mean_duration_s)

    def _resume(self) -> None:
        sample = self._buffer.pop()
        assert sample is not None
        self._state = PLAYING
        if self._catch_up:  # on schedule (never below target − 1), blended from where it is
            current = self._commanded_state()
            self._segment = self._segment_to(sample, self._end_state)
            self._end_state = _state_of(sample)
            self._segment_t_s = 0.0
            self._advance_capped(self._overdue_s)
            self._skew.reset(self._target_fill - 0.5)
            self._window_min, self._window_t_s = math.inf, 0.0
            self._plan_blend(current)
        else:  # thesis principle 2: as if the sample had come on time
            self._segment = self._segment_to(sample, self._end_state)
            self._end_state = _state_of(sample)
            self._segment_t_s = self._overdue_s
            self._advance_segments()

    def _start_ramp(self) -> None:
        g = self._guard
        current = [*self._cmd_position, *g.command[0:3], *g.acceleration[0:3]]
        budget = self._stop_budget(current)
        plan = self._planner.ramp_to_zero(current, budget)
        self._last_stop_budget = budget if budget is not None and plan is not None else 0.0
        if plan is not None:
            self._last_stop_planned = (budget if budget is not None
                                       else self._planner.norm_acceleration,
                                       self._planner.norm_jerk)
        if budget is not None and plan is not None \
                and budget > self._planner.norm_acceleration:
            g.widen_translation_acceleration(budget)
            self._guard_widened = True
        self._blend = None  # the ramp starts from the commanded state, blend included
        self._state = RAMPING_DOWN
        self._segment = plan if plan is not None else HoldSegment(current[0:3], (0, 0, 0), 0.0)
        self._segment_t_s = 0.0

    def _stop_budget(self, current: list[float]) -> float | None:
        """The stop's norm acceleration for this configuration (`stop_acceleration`), or None:
        within the profile (none given, no motion, or no budget left: the moving
        configuration alone uses the joint limits up, and braking at the profile's is what
        takes that term down fastest). A budget below the profile's is kept: braking harder
        there would move a joint beyond its limit."""
        if self._stop_acceleration is None:
            return None
        shares = self._planner.stop_shares(current[3:6], current[6:9])
        if shares is None:
            return None
        budget = self._stop_acceleration(current[3:6], shares)
        return budget if budget > 0.0 else None

    # ---------------------------------------------------------------- statistics
    @property
    def state(self) -> StreamerState:
        return self._state

    @property
    def last_output(self) -> TickOutput:
        """What the last `tick` returned (the same instance, overwritten every tick)."""
        return self._out

    @property
    def follower_limits(self) -> AxisLimits:
        """The per-axis limits the follower plans within at present (m/s, m/s², m/s³)."""
        return self._follower.limits

    @property
    def stats(self) -> StreamerStats:
        b = self._buffer
        return StreamerStats(
            state=self._state,
            fill=len(b),
            target_fill=self._target_fill,
            underruns=self._underruns,
            late=b.late,
            duplicates=b.duplicates,
            dropped_overflow=b.dropped_overflow,
            rejected=self._rejected,
            last_reject_reason=self._last_reason,
            rejected_by_reason=dict(self._by_reason),
            drift_m=self._drift_m,
            clamps=self._guard.clamps,
            skew_factor=self._skew.factor,
            catch_ups=self._catch_ups,
            planner_failures=self._planner.failures,
            sequence_gaps=self._gaps,
            ignored_after_stop=self._ignored,
            skipped=self._skipped,
            tracking_episodes=(self._episodes if self._tracker is None
                               else self._tracker.episodes),
            last_tracking_episode=(self._last_episode if self._tracker is None
                                   else self._tracker.last_episode),
            identified_lag_s=self._lag.lag_s,
            lead_s=self._lead_s,
            lag_identified=self._lag.identified,
            last_stop_acceleration_m_s2=self._last_stop_budget,
            last_stop_planned_m_s2=self._last_stop_planned[0],
            last_stop_planned_jerk_m_s3=self._last_stop_planned[1],
            finished_tracking_episodes=self._finished_episodes,
            time_off_reference_s=self._time_off_s,
            # a running episode counts too: a model that keeps the command off the path is
            # still told how far
            farthest_off_reference_m=max(self._farthest_m, self._off_max_m
                                         if self._off_since_ns is not None else 0.0),
        )
