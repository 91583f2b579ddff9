"""Frozen, self-validating configuration of the `Streamer` and its output/statistics types."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.trajectory.reference_tracking import TrackingEpisode

Vector3 = tuple[float, float, float]


class StreamerState(enum.Enum):
    """Playout state; see `Streamer` for the transitions."""

    WAITING_FOR_FILL = "waiting_for_fill"
    PLAYING = "playing"
    HOLDING = "holding"
    RAMPING_DOWN = "ramping_down"
    STOPPED = "stopped"


def _check(ok: bool, name: str, value: object, valid: str) -> None:
    if not ok:
        raise ConfigError(f"StreamerConfig.{name} = {value!r} is invalid; valid: {valid}")


OVER_LIMIT_POLICIES = ("pursue", "follow", "rejoin", "track", "clamp")
"""StreamerConfig.over_limit_policy choices, the default first."""


@dataclass(frozen=True)
class StreamerConfig:
    """Parameters of the 1 kHz trajectory streamer (SI units; positions in the robot base frame).

    target_fill: samples buffered before playout starts and kept buffered (thesis: 3).
    capacity: jitter-buffer capacity; overflow drops the oldest sample.
    hold_timeout_s: how long an underrun holds the last velocity before ramping to zero.
    resume_policy: 'full_duration' (thesis principle 2) or 'catch_up' (start and resume on
        schedule with a Ruckig blend within `blend_fraction` of the limits; skips excess fill).
    drift_policy: 'reference' (segments chain at reference ends) or 'measured' (bounded
        correction towards the measured position, or the commanded one if none is given).
    max_drift_correction_m_s, drift_gain_per_s: bound and gain of that correction.
    skew_bound, skew_gain_per_s, skew_integral_gain_per_s2: playout-rate regulation to keep
        the fill at target (proportional and integral: trajectory/clock_skew.py).
    adapt_target_fill, min_target_fill, max_target_fill: adapt target to arrival jitter.
    interpolation: 'quintic' (p, v, a continuous) or 'cubic' (p, v continuous; comparison).
    tick_s: robot command period. max_duration_s: longest admissible sample duration.
    limit_scale: fraction of the robot's limits the guard enforces (margin for rounding).
    ruckig_fraction: fraction of the norm limits used by stop ramps.
    blend_fraction: fraction of the norm limits a catch-up blend (start in motion, resume after
        an underrun, skip ahead) may add on top of the reference; the guard keeps the sum safe.
    skip_window_s: lag recovery: when the fill (buffered samples plus the rest of the current
        segment) has stayed at least `skip_threshold` samples above its nominal lowest value
        (target − 1) for this long (and at least 5 sample periods), its lowest excess over that
        time is skipped (oldest first) with a blend onto the newer reference. 0 = never skip
        (the skew regulation alone then recovers, at skew_bound).
    over_limit_policy: what the streamer does when the guard has to clamp the wish while
        playing (a reference livelier than the robot's limits): 'pursue' (the default: while
        the guard clamps, wish the next velocity of a critically damped second-order pursuit
        of the reference, its acceleration fed forward, natural frequency
        `pursuit_bandwidth_hz`; once the guard no longer clamps, blend onto the reference as
        'rejoin' does), 'rejoin' (play the clamped wish; once the guard no longer clamps,
        blend from the command onto the reference within `blend_fraction`, as after a skip),
        'track' (trajectory/reference_tracking.py: re-plan every tick with Ruckig from the
        command to the moving reference, within `tracking_fraction` of the limits per axis,
        until back on it) or 'clamp' (play the clamped wish; the offset it leaves stays until
        a blend or the drift correction takes it), or 'follow' (trajectory/follower.py:
        every tick, while playing or holding, the time-optimal plan onto the reference within
        a box inside the joint map's worst-direction norms, its brake kept within the range
        the reference covered over `range_window_s` and where the reference would stop; no
        blends). Each episode is counted
        with how far and how long the command was off. benchmarks/bench_joint_limits.py and
        benchmarks/bench_follower.py compare them.
    range_window_s: 'follow': how long the reference's range is remembered, [0.01, 60] s.
    lag_compensation: the robot's own lag τ is identified online from the commanded and the
        measured position (trajectory/lag_identification.py; the loop then passes the
        measured position in) and, once identified, while playing, the command plays the
        reference τ ahead (reached smoothly, in about a second)
        along the buffered samples -- at most (target fill − 1) sample periods, what the fill
        keeps buffered -- so that the end effector, τ behind its command, is on the playout
        time's reference. The identified τ (or `default_lag_s`, [0, 0.2] s, until the fit
        converges) is in the statistics whether compensating or not.
    pursuit_bandwidth_hz: the pursuit's natural frequency, (0, 50] Hz: low, the command gives
        up the amplitude the limits cannot render; high, it chases it (and overshoots).
    admission_factor: samples are admitted with velocity and acceleration up to this many
        times the robot's Cartesian limits, and positions that move up to this many times its
        velocity limit since the last sample; they are followed within the limits
        (over_limit_policy), never dropped. Beyond it a sample is refused as malformed, [1, 100].
    workspace_*: admissible sample positions, a box and a sphere (Panda reach ~0.855 m from
        the shoulder at z = 0.333 m). start_tolerance_m: first sample's distance to start.
    """

    target_fill: int = 3
    capacity: int = 16
    over_limit_policy: str = "pursue"
    range_window_s: float = 1.0
    lag_compensation: bool = False
    default_lag_s: float = 0.015
    pursuit_bandwidth_hz: float = 0.25
    admission_factor: float = 10.0
    tracking_fraction: float = 0.9
    hold_timeout_s: float = 0.05
    resume_policy: str = "catch_up"
    drift_policy: str = "reference"
    max_drift_correction_m_s: float = 0.05
    drift_gain_per_s: float = 2.0
    skew_bound: float = 0.02
    skew_gain_per_s: float = 0.5
    skew_integral_gain_per_s2: float = 0.25
    adapt_target_fill: bool = False
    min_target_fill: int = 2
    max_target_fill: int = 8
    interpolation: str = "quintic"
    tick_s: float = 0.001
    max_duration_s: float = 0.25
    limit_scale: float = 0.95
    ruckig_fraction: float = 0.9
    blend_fraction: float = 0.5
    skip_window_s: float = 0.15
    skip_threshold: float = 1.0
    workspace_box_min_base_m: Vector3 = (-0.9, -0.9, 0.0)
    workspace_box_max_base_m: Vector3 = (0.9, 0.9, 1.3)
    workspace_center_base_m: Vector3 = (0.0, 0.0, 0.333)
    workspace_radius_m: float = 0.855
    start_tolerance_m: float = 0.05

    def __post_init__(self) -> None:
        _check(
            1 <= self.target_fill <= self.capacity,
            "target_fill",
            self.target_fill,
            f"integer in [1, capacity={self.capacity}]",
        )
        _check(1 <= self.capacity <= 4096, "capacity", self.capacity, "integer in [1, 4096]")
        _check(self.over_limit_policy in OVER_LIMIT_POLICIES, "over_limit_policy",
               self.over_limit_policy, "one of " + ", ".join(map(repr, OVER_LIMIT_POLICIES)))
        _check(0.01 <= self.range_window_s <= 60.0, "range_window_s", self.range_window_s,
               "[0.01, 60] s")
        _check(isinstance(self.lag_compensation, bool), "lag_compensation",
               self.lag_compensation, "true or false")
        _check(0.0 <= self.default_lag_s <= 0.2, "default_lag_s", self.default_lag_s,
               "[0, 0.2] s")
        _check(0.0 < self.pursuit_bandwidth_hz <= 50.0, "pursuit_bandwidth_hz",
               self.pursuit_bandwidth_hz, "(0, 50] Hz")
        _check(1.0 <= self.admission_factor <= 100.0, "admission_factor",
               self.admission_factor, "[1, 100]")
        _check(0.0 < self.tracking_fraction <= 1.0, "tracking_fraction", self.tracking_fraction,
               "(0, 1]")
        _check(0.0 <= self.hold_timeout_s <= 5.0, "hold_timeout_s", self.hold_timeout_s, "[0, 5] s")
        _check(
            self.resume_policy in ("full_duration", "catch_up"),
            "resume_policy",
            self.resume_policy,
            "'full_duration' or 'catch_up'",
        )
        _check(
            self.drift_policy in ("reference", "measured"),
            "drift_policy",
            self.drift_policy,
            "'reference' or 'measured'",
        )
        _check(
            0.0 <= self.max_drift_correction_m_s <= 0.5,
            "max_drift_correction_m_s",
            self.max_drift_correction_m_s,
            "[0, 0.5] m/s",
        )
        _check(
            0.0 <= self.drift_gain_per_s <= 100.0,
            "drift_gain_per_s",
            self.drift_gain_per_s,
            "[0, 100] 1/s",
        )
        _check(0.0 <= self.skew_bound <= 0.1, "skew_bound", self.skew_bound, "[0, 0.1]")
        _check(
            0.0 <= self.skew_gain_per_s <= 10.0,
            "skew_gain_per_s",
            self.skew_gain_per_s,
            "[0, 10] 1/s",
        )
        _check(0.0 <= self.skew_integral_gain_per_s2 <= 10.0, "skew_integral_gain_per_s2",
               self.skew_integral_gain_per_s2, "[0, 10] 1/s²")
        _check(
            1 <= self.min_target_fill <= self.max_target_fill <= self.capacity,
            "min_target_fill/max_target_fill",
            (self.min_target_fill, self.max_target_fill),
            f"1 <= min <= max <= capacity={self.capacity}",
        )
        _check(
            self.interpolation in ("quintic", "cubic"),
            "interpolation",
            self.interpolation,
            "'quintic' or 'cubic'",
        )
        _check(1e-4 <= self.tick_s <= 0.01, "tick_s", self.tick_s, "[0.0001, 0.01] s")
        _check(
            self.tick_s < self.max_duration_s <= 5.0,
            "max_duration_s",
            self.max_duration_s,
            "(tick_s, 5] s",
        )
        _check(0.0 < self.limit_scale <= 1.0, "limit_scale", self.limit_scale, "(0, 1]")
        _check(0.0 < self.ruckig_fraction <= 1.0, "ruckig_fraction", self.ruckig_fraction, "(0, 1]")
        _check(0.0 < self.blend_fraction <= 1.0, "blend_fraction", self.blend_fraction, "(0, 1]")
        _check(0.0 <= self.skip_window_s <= 10.0, "skip_window_s", self.skip_window_s, "[0, 10] s")
        _check(
            1.0 <= self.skip_threshold <= self.capacity,
            "skip_threshold",
            self.skip_threshold,
            f"[1, capacity={self.capacity}] samples",
        )
        for name in (
            "workspace_box_min_base_m",
            "workspace_box_max_base_m",
            "workspace_center_base_m",
        ):
            v = getattr(self, name)
            _check(
                len(v) == 3 and all(math.isfinite(float(x)) for x in v),
                name,
                v,
                "three finite floats (m)",
            )
        lo, hi = self.workspace_box_min_base_m, self.workspace_box_max_base_m
        _check(
            all(lo[i] < hi[i] for i in range(3)),
            "workspace_box_min_base_m",
            lo,
            f"each component below workspace_box_max_base_m={hi}",
        )
        _check(
            0.0 < self.workspace_radius_m <= 2.0,
            "workspace_radius_m",
            self.workspace_radius_m,
            "(0, 2] m",
        )
        _check(
            0.0 <= self.start_tolerance_m <= 1.0,
            "start_tolerance_m",
            self.start_tolerance_m,
            "[0, 1] m",
        )


@dataclass(frozen=True)
class StreamerStats:
    """Snapshot of the streamer's counters (taken when `Streamer.stats` is read)."""

    state: StreamerState
    fill: int
    target_fill: int
    underruns: int
    late: int
    duplicates: int
    dropped_overflow: int
    rejected: int
    last_reject_reason: str | None
    rejected_by_reason: dict[str, int]
    drift_m: float
    clamps: int
    skew_factor: float
    catch_ups: int
    planner_failures: int
    sequence_gaps: int
    ignored_after_stop: int
    skipped: int = 0
    tracking_episodes: int = 0
    """Times the command left a reference the limits could not follow (over_limit 'track')."""
    last_tracking_episode: TrackingEpisode | None = None
    finished_tracking_episodes: int = 0
    """Episodes over (the command back on the reference), and their time off it in all, s,
    and the farthest any went, m: totals, so a reader at a lower rate can take differences."""
    time_off_reference_s: float = 0.0
    farthest_off_reference_m: float = 0.0
    identified_lag_s: float = 0.0
    """The robot's lag the streamer identified (trajectory/lag_identification.py), s, or
    StreamerConfig.default_lag_s while `lag_identified` is False (no motion yet, or a fit
    outside [0, 0.2] s)."""
    lag_identified: bool = False
    lead_s: float = 0.0
    """lag_compensation: how far ahead of the playout time the command plays, s (0 until the
    lag is identified, then towards it within what the fill keeps buffered)."""
    last_stop_acceleration_m_s2: float = 0.0
    """The norm acceleration budget the last stop ramp braked with (the configuration's joint
    limits, `Streamer(stop_acceleration=)`), m/s²; 0.0: no stop yet, or it braked with the
    profile's `ruckig_fraction` (no budget given or left)."""
    last_stop_planned_m_s2: float = 0.0
    """The norm acceleration the last stop ramp was planned with, m/s²: the budget above, or
    the planner's own (`ruckig_fraction` of the profile's, or of the joint map's worst
    direction at the configuration where the stop began); 0.0: no stop ramp yet."""
    last_stop_planned_jerk_m_s3: float = 0.0
    """The norm jerk that ramp was planned with, m/s³."""


@dataclass
class TickOutput:
    """Result of one tick. The streamer reuses ONE instance and overwrites it every tick:
    copy what you keep (`copy()`).

    twist_base: (6,) command [vx, vy, vz (m/s), wx, wy, wz (rad/s)], feasible by the robot's
        backward-Euler judgement. The reference (for logging): position_base_m (3,),
        velocity_base_m_s, acceleration_base_m_s2, jerk_base_m_s3 (a catch-up blend
        included); path_position_base_m (3,) the samples' path alone where the command plays
        it (the playout time, plus the lead with lag_compensation; no blend: where the model
        was); commanded_position_base_m is the integral of the
        commands. clamped: the guard changed the command this tick.
    """

    twist_base: np.ndarray = field(default_factory=lambda: np.zeros(6))
    position_base_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity_base_m_s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    acceleration_base_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    jerk_base_m_s3: np.ndarray = field(default_factory=lambda: np.zeros(3))
    commanded_position_base_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    state: StreamerState = StreamerState.WAITING_FOR_FILL
    clamped: bool = False
    now_ns: int = 0
    path_position_base_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def copy(self) -> TickOutput:
        """An independent copy (the streamer's instance changes on the next tick)."""
        return TickOutput(
            self.twist_base.copy(),
            self.position_base_m.copy(),
            self.velocity_base_m_s.copy(),
            self.acceleration_base_m_s2.copy(),
            self.jerk_base_m_s3.copy(),
            self.commanded_position_base_m.copy(),
            self.state,
            self.clamped,
            self.now_ns,
            self.path_position_base_m.copy(),
        )
