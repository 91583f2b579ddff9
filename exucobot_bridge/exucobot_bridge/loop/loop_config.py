"""Configuration of the franka_bridge control loop (picklable: it crosses to the loop process)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

from exucobot_bridge.effort.inertia_compensation import InertiaCompensationConfig
from exucobot_bridge.errors import ConfigError
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA, LimitProfile
from exucobot_bridge.trajectory.streamer_config import StreamerConfig

BACKENDS = ("mock", "fr3", "panda")
# The limit profile each real backend drives; the mock takes its own (mock.limits).
BACKEND_LIMITS = {"fr3": FR3, "panda": PANDA}


@dataclass(frozen=True)
class ScriptedPush:
    """A user push the mock robot feels: `force_base_n` (3,) N from `start_s` for `duration_s`
    (robot time since the first reference sample arrived, i.e. once the simulation runs — so
    the push never falls into mbs_sim's calibration window), with 20 ms linear ramps at both
    ends (a hand is not a step)."""

    force_base_n: tuple[float, float, float]
    start_s: float
    duration_s: float
    ramp_s: float = 0.02

    def __post_init__(self) -> None:
        if len(self.force_base_n) != 3 or not all(math.isfinite(f) for f in self.force_base_n):
            raise ConfigError(f"scripted push force_base_n={self.force_base_n!r} must be 3 "
                              "finite numbers (N)")
        for name in ("start_s", "duration_s", "ramp_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ConfigError(f"scripted push {name}={value!r} must be finite and >= 0 (s)")

    def force_at(self, t_s: float) -> float:
        """Scale 0..1 of the push at time t_s."""
        u = t_s - self.start_s
        if u <= 0.0 or u >= self.duration_s:
            return 0.0
        r = max(self.ramp_s, 1e-9)
        return min(1.0, u / r, (self.duration_s - u) / r)


@dataclass(frozen=True)
class LoopConfig:
    """backend: 'mock' | 'fr3' | 'panda'; franka: the real backends' connection and collision
    thresholds (robot/franka_config.py); the limit profile follows the backend (`robot_limits`).
    realtime: pace the mock to the wall clock (tests may run
    it faster). auto_recover: recover from a robot error by itself after `auto_recover_delay_s`
    (otherwise only the recover service does). user_wrench_delay_s: a topic-fed user wrench
    (`/franka/user_wrench`, the mock's input and a simulator's injected push) is applied this
    long after its header stamp, so that node stalls shorter than this do not bend a replayed
    push (bridge/user_wrench_playout.py); 0 applies it on arrival. user_wrench_timeout_s: a
    user wrench due longer ago than this is treated as zero (hand released).
    parent_check_ticks: how often the loop checks that its node process is still alive (it
    ramps to a stop when not). stop_timeout_s: how long (wall clock) a stop waits for the loop
    to ramp to rest and finish the motion before its process is terminated (+2 s); the ramp
    itself is short in robot time, but a starved machine or a slow simulator stretches it.

    joint_limit_margin: the streamer plays within this share of the robot's joint velocity,
    acceleration and jerk limits, mapped through the Jacobian of the commanded joints every
    `joint_map_ticks` ticks, every `joint_map_ticks_near_limits` while a joint's position
    limit narrows its velocity room (kinematics/joint_rate_map.py; the guard judges every command in
    joint space), and within the robot's Cartesian limits. The robot judges the joint motion a
    Cartesian command implies (`cartesian_motion_generator_joint_*` errors), and what that
    allows depends on the configuration and the direction: around the Panda's ready pose about
    4 m/s² along z, 6 along y, 2.4 along x. 0: play within the fixed envelope_* box alone (as
    before issue 13; then it must be set).
    envelope_*: optional caps on the translation norms (m/s, m/s², m/s³), below the robot's
    own Cartesian limits; inf (default): none. With joint_limit_margin 0 they are the only
    limits besides the Cartesian ones: 0.5, 1.5, 750 hold the Panda's joints around the ready
    pose (joint 2's 7.5 rad/s², 3750 rad/s³, 2.175 rad/s through rows of the pseudo-inverse
    up to ~4.4 rad/m); with the robot's full 6500 m/s³ a stop ramp tripped
    `cartesian_motion_generator_joint_acceleration_discontinuity` on the mock Panda.

    loop_nice: CPU niceness the loop process asks for (root / CAP_SYS_NICE; without the right
    it keeps its niceness and says so): on a shared standard kernel the 1 kHz loop must win the
    CPU against the nodes. (libfranka's realtime_config 'enforce' on an RT kernel goes further.)

    period_histogram_path: when set, the loop process writes its loop-period histogram there
    (JSON, `loop_period_summary`) when it ends — for benchmarks.

    tracking_error_bound_m: how far the measured end effector may be from where the commands
    should have taken it (loop/tracking_watchdog.py) before the loop stops within limits and
    reports `tracking_error_exceeded`; recovered like a robot error (recover service, or
    `auto_recover`).

    stop_joint_margin: a stop (stall of the references, a requested stop, a tracking fault)
    brakes as hard as the joint acceleration limits allow at the configuration where it
    begins, times this margin (kinematics/stop_budget.py), when that is more than the
    envelope's; 0 brakes within the envelope. The margin covers the configuration's change
    during the stop and the robot's own inverse kinematics (the budget maps through the Panda
    model's pseudo-inverse at the knob, `mock.ee_offset_m`).

    inertia_compensation: the apparent EE mass removed from the published wrench with the
    measured EE acceleration (effort/inertia_compensation.py). Without it an unmodelled mass
    about twice the simulated one makes the haptic loop oscillate (docs/stability.md)."""

    backend: str = "mock"
    streamer: StreamerConfig = field(default_factory=StreamerConfig)
    mock: MockPandaConfig = field(default_factory=MockPandaConfig)
    franka: FrankaConfig = field(default_factory=FrankaConfig)
    realtime: bool = True
    auto_recover: bool = False
    auto_recover_delay_s: float = 1.0
    scripted_push: ScriptedPush | None = None
    user_wrench_delay_s: float = 0.05
    user_wrench_timeout_s: float = 0.2
    parent_check_ticks: int = 100
    stop_timeout_s: float = 5.0
    envelope_velocity_m_s: float = math.inf
    envelope_acceleration_m_s2: float = math.inf
    envelope_jerk_m_s3: float = math.inf
    joint_limit_margin: float = 0.9
    joint_map_ticks: int = 10
    joint_map_ticks_near_limits: int = 2
    stop_joint_margin: float = 0.9
    inertia_compensation: InertiaCompensationConfig = field(
        default_factory=InertiaCompensationConfig)
    loop_nice: int = -10
    period_histogram_path: str = ""
    tracking_error_bound_m: float = 0.03

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ConfigError(f"unknown backend {self.backend!r}; choose one of: "
                              f"{', '.join(BACKENDS)}")
        for name in ("auto_recover_delay_s", "user_wrench_timeout_s", "stop_timeout_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ConfigError(f"{name}={value!r} must be a positive number of seconds")
        if not math.isfinite(self.user_wrench_delay_s) or self.user_wrench_delay_s < 0.0:
            raise ConfigError(f"user_wrench_delay_s={self.user_wrench_delay_s!r} must be a "
                              "number of seconds >= 0")
        envelope = ("envelope_velocity_m_s", "envelope_acceleration_m_s2", "envelope_jerk_m_s3")
        for name in envelope:
            value = getattr(self, name)
            if math.isnan(value) or value <= 0.0:
                raise ConfigError(f"{name}={value!r} must be a positive number (inf: no cap "
                                  "beyond the robot's Cartesian limits)")
        if not (math.isfinite(self.joint_limit_margin) and 0.0 <= self.joint_limit_margin <= 1.0):
            raise ConfigError(f"joint_limit_margin={self.joint_limit_margin!r} must be in [0, 1] "
                              "(a fraction of the joint limits; 0: the envelope_* box alone)")
        if self.joint_limit_margin == 0.0:
            unbounded = [name for name in envelope if math.isinf(getattr(self, name))]
            if unbounded:
                raise ConfigError(
                    f"joint_limit_margin=0 plays within the envelope_* box alone, but "
                    f"{', '.join(unbounded)} is unbounded: set it (0.5 m/s, 1.5 m/s², "
                    "750 m/s³ keep the Panda's joints within their limits around the ready pose)")
        for name in ("joint_map_ticks", "joint_map_ticks_near_limits"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ConfigError(f"{name}={getattr(self, name)!r} must be an integer >= 1")
        if not (math.isfinite(self.stop_joint_margin) and 0.0 <= self.stop_joint_margin <= 1.0):
            raise ConfigError(f"stop_joint_margin={self.stop_joint_margin!r} must be in [0, 1] "
                              "(a fraction of the joint acceleration limits; 0: the envelope)")
        if not math.isfinite(self.tracking_error_bound_m) or self.tracking_error_bound_m <= 0.0:
            raise ConfigError(f"tracking_error_bound_m={self.tracking_error_bound_m!r} must be a "
                              "positive distance in metres")
        if not -20 <= self.loop_nice <= 19:
            raise ConfigError(f"loop_nice={self.loop_nice} must be in [-20, 19]")
        if self.parent_check_ticks < 1:
            raise ConfigError(f"parent_check_ticks={self.parent_check_ticks} must be >= 1")


READY_POSE_ENVELOPE: Mapping[str, float] = MappingProxyType({
    "envelope_velocity_m_s": 0.5, "envelope_acceleration_m_s2": 1.5, "envelope_jerk_m_s3": 750.0})
"""The fixed box that keeps the Panda's joints within their limits around the ready pose, for
`LoopConfig(joint_limit_margin=0.0, **READY_POSE_ENVELOPE)` (the streamer before issue 13)."""


def robot_limits(config: LoopConfig) -> LimitProfile:
    """The limit profile of the configured robot: FR3 for fr3, Panda for panda, the mock's own."""
    return BACKEND_LIMITS.get(config.backend, config.mock.limits)


def envelope_profile(config: LoopConfig) -> LimitProfile:
    """The robot's limit profile with translation limits narrowed to the joint-safe envelope."""
    p = robot_limits(config)
    return replace(
        p,
        translation_velocity_m_s=min(p.translation_velocity_m_s, config.envelope_velocity_m_s),
        translation_acceleration_m_s2=min(p.translation_acceleration_m_s2,
                                          config.envelope_acceleration_m_s2),
        translation_jerk_m_s3=min(p.translation_jerk_m_s3, config.envelope_jerk_m_s3))
