"""A simulated Panda that takes Cartesian velocity commands at 1 kHz and behaves like the robot.

Per tick (`step(twist_base)`), in this order:

1. The command is judged like the robot judges it: the norms of the translational and rotational
   parts of the command and of its backward-Euler differences at 1 ms (acceleration, jerk) against
   the profile's Cartesian limits; then the joint velocity it maps to (damped pseudo-inverse at the
   commanded configuration, null space pulled toward the home posture) and that velocity's
   differences against the joint limits, and the commanded configuration after the tick against
   the joint position limits. A violation stops the motion with the Franka error of that name.
2. The commanded configuration q_c integrates the commanded joint velocity. The measured joint
   velocity follows the commanded one through a first-order lag of time constant
   `velocity_lag_s` (the robot's internal joint controller plus libfranka's command filter), and
   the measured configuration integrates it. Because the lag has unit DC gain, q lags q_c while
   moving and meets it when the motion stops: no drift.
3. The estimated external wrench (Franka's O_F_ext_hat_K: the effort the robot applies to
   compensate, i.e. minus the user's push) = −user wrench + pose-dependent static offsets (thesis
   Table 3.1/3.2) + Gaussian noise (thesis: σ 0.007–0.03 N, 0.001–0.005 N·m) + m·a of the
   unmodelled end-effector mass at the measured EE acceleration. Any axis above the collision
   threshold stops the motion with `cartesian_reflex`.
4. The simulated clock advances by exactly 1 ms.

The clock is a quartz, like the robot's: when the controller is late, `miss_periods(n)` lets n
periods pass without a command, as the robot does when packets do not arrive in time. The robot
keeps executing the last received twist (mapped to the joints at the current configuration each
period); the missed periods are not judged (no command arrived), and the next received command
is judged against the last received one — the backward-Euler model of the limit guard, which
sees exactly the commands sent. The misses lower `control_command_success_rate` (the fraction
of the last 100 periods whose command arrived), and more than `max_consecutive_misses` in a row
stop the motion with `communication_constraints_violation`, as libfranka does.

After an error the motion is stopped, exactly like libfranka: `step` raises `RobotError` once, the
robot brakes, later commands are ignored (the returned state carries the error) until `recover()`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.read_only import read_only_copy, read_only_in_place
from exucobot_bridge.robot.backend import (
    CARTESIAN_ACCELERATION_DISCONTINUITY,
    CARTESIAN_JOINT_ACCELERATION_DISCONTINUITY,
    CARTESIAN_JOINT_POSITION_LIMITS_VIOLATION,
    CARTESIAN_JOINT_VELOCITY_DISCONTINUITY,
    CARTESIAN_JOINT_VELOCITY_LIMITS_VIOLATION,
    CARTESIAN_REFLEX,
    CARTESIAN_VELOCITY_DISCONTINUITY,
    CARTESIAN_VELOCITY_LIMITS_VIOLATION,
    CONTROL_PERIOD_NS,
    CONTROL_PERIOD_S,
    MODE_IDLE,
    MODE_MOVE,
    MODE_REFLEX,
    RobotError,
    RobotState,
    RobotStateError,
)
from exucobot_bridge.robot.static_offsets import StaticOffsetModel
from exucobot_bridge.robot.stop_ramp import stop_ramp
from exucobot_bridge.trajectory.limit_profiles import PANDA, LimitProfile

# Not a franka::Errors member: libfranka itself rejects non-finite commands and aborts control.
COMMAND_NOT_FINITE = "command_not_finite"
# franka::Errors member: too many consecutive command packets missed their period.
COMMUNICATION_CONSTRAINTS_VIOLATION = "communication_constraints_violation"
SUCCESS_RATE_WINDOW = 100  # libfranka: the last 100 control commands
WrenchProfile = Callable[[float], np.ndarray]
_READY = tuple(float(x) for x in READY_Q_RAD)
_SETTLE_TICKS_MAX = 2000


def _vector7(name: str, value: tuple[float, ...]) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (7,) or not np.all(np.isfinite(array)):
        raise ConfigError(f"{name} must be 7 finite joint angles in rad, got {value!r}")
    return array


@dataclass(frozen=True)
class MockPandaConfig:
    """Parameters of the simulated Panda (validated on construction; ConfigError names the field).

    Attributes:
        limits: the robot's Cartesian and joint limits (PANDA or FR3).
        ee_offset_m: EE distance from the flange along its z axis, m (thesis knob: 0.060).
        q_start_rad: configuration at construction; default Franka's ready pose.
        q_home_rad: null-space target posture; default the ready pose.
        nullspace_gain_1_s: pull toward q_home, 1/s. It fades in over `nullspace_ramp_s` after
            start() and out in finish(), so switching it never jumps a joint velocity.
        nullspace_ramp_s: duration of that fade (quintic smoothstep), s.
        damping: damping of the pseudo-inverse (same units as the Jacobian's singular values).
        velocity_lag_s: time constant of the first-order lag from commanded to measured joint
            velocity, s. 15 ms, the middle of the 10–20 ms this project assumes for the Panda's
            internal controller plus libfranka's 100 Hz command low-pass (1.6 ms); no published
            figure exists — replace with a hardware measurement when one is made. 0 = no lag.
        mass_kg: unmodelled end-effector mass whose inertial reaction m·a enters the wrench
            estimate; 0.1 kg ≈ the thesis knob (hollow PLA sphere 70 mm, 5 mm shell, plus flange).
        force_noise_std_n: σ of the noise on each force axis, N (thesis: 0.007–0.03).
        torque_noise_std_nm: σ of the noise on each torque axis, N·m (thesis: 0.001–0.005).
        static_offset_scale: scale of the pose-dependent offsets (1 = thesis Table 3.1 size).
        collision_force_threshold_n: per-axis force that triggers `cartesian_reflex`, N (thesis 40).
        collision_torque_threshold_nm: per-axis torque that triggers `cartesian_reflex`, N·m.
        limit_tolerance: relative slack on every limit, for floating-point rounding only.
        start_time_ns: robot clock at construction, ns.
        max_consecutive_misses: more missed periods in a row than this stop the motion with
            `communication_constraints_violation` (`miss_periods`); 0 = no limit. Default 0:
            this shared, non-real-time machine stalls the loop process for up to ~240 ms
            (README, loop period against franky-sim), which a real robot would not survive
            (it aborts after ~20 lost packets) but which the mock's tests must. Set 20 to judge
            the loop's timing like the robot does.
        seed: seed of the noise generator (same seed, same commands -> same states).
    """

    limits: LimitProfile = PANDA
    ee_offset_m: float = 0.060
    q_start_rad: tuple[float, ...] = _READY
    q_home_rad: tuple[float, ...] = _READY
    nullspace_gain_1_s: float = 0.5
    nullspace_ramp_s: float = 1.0
    damping: float = 1e-3
    velocity_lag_s: float = 0.015
    mass_kg: float = 0.1
    force_noise_std_n: float = 0.02
    torque_noise_std_nm: float = 0.003
    static_offset_scale: float = 1.0
    collision_force_threshold_n: float = 40.0
    collision_torque_threshold_nm: float = 50.0
    limit_tolerance: float = 1e-6
    start_time_ns: int = 0
    max_consecutive_misses: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        ranges = {
            "ee_offset_m": (-0.5, 0.5),
            "nullspace_gain_1_s": (0.0, 50.0),
            "nullspace_ramp_s": (0.01, 60.0),
            "damping": (0.0, 1.0),
            "velocity_lag_s": (0.0, 1.0),
            "mass_kg": (0.0, 20.0),
            "force_noise_std_n": (0.0, 10.0),
            "torque_noise_std_nm": (0.0, 10.0),
            "static_offset_scale": (0.0, 100.0),
            "collision_force_threshold_n": (1e-3, 1e4),
            "collision_torque_threshold_nm": (1e-3, 1e4),
            "limit_tolerance": (0.0, 0.1),
        }
        for name, (low, high) in ranges.items():
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value):
                raise ConfigError(f"{name}={value!r} must be a finite number")
            if not low <= float(value) <= high:
                raise ConfigError(f"{name}={value!r} is outside [{low}, {high}]")
        if not isinstance(self.limits, LimitProfile):
            raise ConfigError(f"limits must be a LimitProfile, got {type(self.limits).__name__}")
        q_min = np.asarray(self.limits.joints.q_min_rad)
        q_max = np.asarray(self.limits.joints.q_max_rad)
        for name in ("q_start_rad", "q_home_rad"):
            q = _vector7(name, getattr(self, name))
            if np.any(q <= q_min) or np.any(q >= q_max):
                raise ConfigError(
                    f"{name}={tuple(q)} leaves the {self.limits.name} joint range "
                    f"[{tuple(q_min)}, {tuple(q_max)}]"
                )
        if not isinstance(self.start_time_ns, numbers.Integral) or self.start_time_ns < 0:
            raise ConfigError(f"start_time_ns={self.start_time_ns!r} must be an integer >= 0")
        if not isinstance(self.max_consecutive_misses, numbers.Integral) or not (
            0 <= self.max_consecutive_misses <= 1_000_000
        ):
            raise ConfigError(
                f"max_consecutive_misses={self.max_consecutive_misses!r} must be an integer in "
                "[0, 1000000] (0 = no limit)"
            )
        if not isinstance(self.seed, numbers.Integral):
            raise ConfigError(f"seed={self.seed!r} must be an integer")


class MockPanda:
    """Simulated Panda implementing `RobotBackend`; see the module docstring for one tick."""

    def __init__(self, config: MockPandaConfig | None = None) -> None:
        self.config = config if config is not None else MockPandaConfig()
        cfg = self.config
        lim = cfg.limits
        slack = 1.0 + cfg.limit_tolerance
        self._cart_limits = (
            (lim.translation_velocity_m_s * slack, lim.rotation_velocity_rad_s * slack),
            (lim.translation_acceleration_m_s2 * slack, lim.rotation_acceleration_rad_s2 * slack),
            (lim.translation_jerk_m_s3 * slack, lim.rotation_jerk_rad_s3 * slack),
        )
        joints = lim.joints
        self._inv_dq_max = 1.0 / (np.asarray(joints.dq_max_rad_s) * slack)
        self._inv_ddq_max = 1.0 / (np.asarray(joints.ddq_max_rad_s2) * slack)
        self._inv_dddq_max = 1.0 / (np.asarray(joints.dddq_max_rad_s3) * slack)
        q_min, q_max = np.asarray(joints.q_min_rad), np.asarray(joints.q_max_rad)
        self._q_mid, self._q_half = 0.5 * (q_max + q_min), 0.5 * (q_max - q_min)
        self._inv_dq_max_list = self._inv_dq_max.tolist()  # _judge_joints' Python floats
        self._inv_ddq_max_list = self._inv_ddq_max.tolist()
        self._inv_dddq_max_list = self._inv_dddq_max.tolist()
        self._q_mid_list, self._q_half_list = self._q_mid.tolist(), self._q_half.tolist()
        self._kin = PandaKinematics(ee_offset_m=cfg.ee_offset_m, limits=lim)
        self._offsets = StaticOffsetModel(scale=cfg.static_offset_scale)
        self._q_home = np.asarray(cfg.q_home_rad, dtype=float)
        lag_s = cfg.velocity_lag_s
        self._alpha = 1.0 if lag_s == 0.0 else 1.0 - math.exp(-CONTROL_PERIOD_S / lag_s)
        self._noise_std = np.array([cfg.force_noise_std_n] * 3 + [cfg.torque_noise_std_nm] * 3)
        self._thresholds = np.array(
            [cfg.collision_force_threshold_n] * 3 + [cfg.collision_torque_threshold_nm] * 3
        )
        self._rng = np.random.default_rng(cfg.seed)
        self._time_ns = cfg.start_time_ns
        self._q = np.asarray(cfg.q_start_rad, dtype=float).copy()
        self._dq = np.zeros(7)
        self._q_c = self._q.copy()
        self._user_wrench = np.zeros(6)
        self._user_profile: WrenchProfile | None = None
        self._mode = MODE_IDLE
        self._error: str | None = None
        self._arrived = bytearray([1]) * SUCCESS_RATE_WINDOW  # 1 = that period's command came
        self._arrived_index = 0
        self._arrived_sum = SUCCESS_RATE_WINDOW
        self._consecutive_misses = 0
        self.missed_periods = 0  # total, for statistics
        self._reset_command_history()
        self._kin.update(self._q)
        self._ee_velocity = np.zeros(3)
        self._state = self._measure(np.zeros(3))

    # --- user input ----------------------------------------------------------------------------

    def set_user_wrench_base(self, wrench_base: np.ndarray) -> None:
        """Wrench (6,) [N, N·m] the user exerts on the EE, base frame, from the next tick on.

        Clears a scripted profile.
        """
        wrench = np.asarray(wrench_base, dtype=float)
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ValueError(f"user wrench must be 6 finite values, got {wrench_base!r}")
        self._user_wrench = wrench.copy()
        self._user_profile = None

    def set_user_wrench_profile(self, profile: WrenchProfile | None) -> None:
        """Scripted user wrench: `profile(t_s)` -> (6,) at robot time t_s (s); None clears it."""
        self._user_profile = profile
        if profile is None:
            self._user_wrench = np.zeros(6)

    # --- RobotBackend ---------------------------------------------------------------------------

    @property
    def state(self) -> RobotState:
        """The state of the last tick."""
        return self._state

    def start(self) -> RobotState:
        """Begin a Cartesian velocity motion from rest (the robot must be idle and still)."""
        if self._mode == MODE_MOVE:
            raise RobotStateError("start() while a motion is running; call finish() first")
        if self._mode == MODE_REFLEX:
            raise RobotStateError(f"start() after '{self._error}'; call recover() first")
        self._q_c = self._q.copy()
        self._reset_command_history()
        self._null_target = 1.0
        self._mode = MODE_MOVE
        self._state = self._with_mode(self._state)
        return self._state

    def step(self, twist_base: np.ndarray) -> RobotState:
        """Judge and execute one tick's twist (6,) [m/s, rad/s]; see the module docstring."""
        if self._mode == MODE_IDLE:
            raise RobotStateError("step() without a running motion; call start() first")
        if self._mode == MODE_REFLEX:
            return self._brake_tick()
        twist = np.asarray(twist_base, dtype=float)
        if twist.shape != (6,):  # a programming error, not a robot event: state unchanged
            raise ValueError(f"twist_base must have shape (6,), got {twist.shape}")
        self._record_period(arrived=True)
        if not np.all(np.isfinite(twist)):
            return self._stop(COMMAND_NOT_FINITE, f"twist {twist} is not finite")
        return self._move_tick(twist)

    def miss_periods(self, periods: int) -> RobotState:
        """`periods` control periods passed without a command (the controller was late).

        Moving: the robot executes the last received twist each period (not judged), the misses
        count into the success rate, and more than `max_consecutive_misses` in a row stop the
        motion with `communication_constraints_violation` (raises RobotError, like `step`).
        After an error the robot brakes; idle, only the clock advances. Returns the state of the
        last period.
        """
        if periods <= 0:
            return self._state
        if self._mode == MODE_REFLEX:
            for _ in range(periods):
                self._brake_tick()
            return self._state
        if self._mode == MODE_IDLE:
            self._time_ns += periods * CONTROL_PERIOD_NS
            self._state = replace(self._state, time_ns=self._time_ns)
            return self._state
        limit = self.config.max_consecutive_misses
        for _ in range(periods):
            self._record_period(arrived=False)
            if limit and self._consecutive_misses > limit:
                return self._stop(
                    COMMUNICATION_CONSTRAINTS_VIOLATION,
                    f"{self._consecutive_misses} consecutive control periods without a command "
                    f"(limit {limit})",
                )
            self._held_tick()
        return self._state

    def finish(self) -> RobotState:
        """Ramp the command to zero within the Cartesian limits, then end the motion (idle)."""
        if self._mode != MODE_MOVE:
            return self._state
        ramp = stop_ramp(self._prev_twist, self._prev_accel, self.config.limits, CONTROL_PERIOD_S)
        for twist in ramp:
            self._move_tick(twist)
        self._null_target = 0.0
        zero = np.zeros(6)
        while self._null_progress > 0.0:
            self._move_tick(zero)
        for _ in range(_SETTLE_TICKS_MAX):
            if np.max(np.abs(self._dq)) <= 1e-9:
                break
            self._move_tick(zero)
        self._mode = MODE_IDLE
        self._state = self._with_mode(self._state)
        return self._state

    def recover(self) -> RobotState:
        """Clear the error after the robot has braked to rest (automaticErrorRecovery); idle."""
        if self._mode == MODE_REFLEX:
            for _ in range(_SETTLE_TICKS_MAX):
                if np.max(np.abs(self._dq)) <= 1e-9:
                    break
                self._brake_tick()
        self._dq[:] = 0.0
        self._q_c = self._q.copy()
        self._consecutive_misses = 0
        self._error = None
        self._mode = MODE_IDLE
        self._reset_command_history()
        self._state = self._measure(np.zeros(3))
        return self._state

    # --- one tick --------------------------------------------------------------------------------

    def _record_period(self, arrived: bool) -> None:
        i = self._arrived_index
        self._arrived_sum += int(arrived) - self._arrived[i]
        self._arrived[i] = int(arrived)
        self._arrived_index = (i + 1) % SUCCESS_RATE_WINDOW
        if arrived:
            self._consecutive_misses = 0
        else:
            self._consecutive_misses += 1
            self.missed_periods += 1

    def _held_tick(self) -> RobotState:
        """One period without a command: the last received twist, mapped at the current
        configuration, not judged. The joint velocity history follows the held motion (so the
        next command is not judged against a stale configuration); the Cartesian history and
        the joint acceleration stay those of the last received command."""
        self._kin.update(self._q_c)
        dq_c = self._kin.joint_velocity_for(
            self._prev_twist, self.config.damping, self._q_home, self._null_gain()
        )
        self._advance_null_fade()
        self._prev_dq_c = dq_c
        self._q_c = self._q_c + dq_c * CONTROL_PERIOD_S
        return self._advance(dq_c, check_reflex=False)

    def _reset_command_history(self) -> None:
        self._prev_twist = np.zeros(6)
        self._prev_accel = np.zeros(6)
        self._prev_dq_c = np.zeros(7)
        self._prev_ddq_c = np.zeros(7)
        self._accel_jerk = (np.zeros(6), np.zeros(6))
        self._ddq_c = np.zeros(7)
        self._null_progress = 0.0  # 0..1 along the fade of the null-space pull
        self._null_target = 0.0

    def _judge_cartesian(self, twist: np.ndarray) -> tuple[str, str] | None:
        accel = (twist - self._prev_twist) * 1000.0
        jerk = (accel - self._prev_accel) * 1000.0
        names = (
            CARTESIAN_VELOCITY_LIMITS_VIOLATION,
            CARTESIAN_VELOCITY_DISCONTINUITY,
            CARTESIAN_ACCELERATION_DISCONTINUITY,
        )
        # Python floats: on (6,) vectors numpy's per-call overhead is most of the 1 kHz tick
        for name, values, (lim_t, lim_r) in zip(
            names, (twist, accel, jerk), self._cart_limits, strict=True
        ):
            tx, ty, tz, rx, ry, rz = values.tolist()
            norm_t = math.sqrt(tx * tx + ty * ty + tz * tz)
            norm_r = math.sqrt(rx * rx + ry * ry + rz * rz)
            if norm_t > lim_t or norm_r > lim_r:
                return name, f"|translation| {norm_t:.6g} (limit {lim_t:.6g}), " + (
                    f"|rotation| {norm_r:.6g} (limit {lim_r:.6g})"
                )
        self._accel_jerk = (accel, jerk)
        return None

    def _judge_joints(self, dq_c: np.ndarray) -> tuple[str, str] | None:
        ddq_c = (dq_c - self._prev_dq_c) * 1000.0
        dddq_c = (ddq_c - self._prev_ddq_c) * 1000.0
        q_next = self._q_c + dq_c * CONTROL_PERIOD_S
        # the four checks of 7 joints in Python floats (numpy's per-call overhead on (7,)
        # vectors was most of this); the verdict itself, rare, is numpy
        for values, inv_limits in ((dq_c, self._inv_dq_max_list),
                                   (ddq_c, self._inv_ddq_max_list),
                                   (dddq_c, self._inv_dddq_max_list)):
            for v, inv in zip(values.tolist(), inv_limits, strict=True):
                if abs(v) * inv > 1.0:
                    return self._joint_verdict(dq_c, ddq_c, dddq_c, q_next)
        for q, mid, half in zip(q_next.tolist(), self._q_mid_list, self._q_half_list,
                                strict=True):
            if abs(q - mid) > half:
                return self._joint_verdict(dq_c, ddq_c, dddq_c, q_next)
        self._ddq_c = ddq_c
        return None

    def _joint_verdict(self, dq_c: np.ndarray, ddq_c: np.ndarray, dddq_c: np.ndarray,
                       q_next: np.ndarray) -> tuple[str, str]:
        """The first limit the joint command breaks, by Franka's name, with the worst joint."""
        checks = (
            (CARTESIAN_JOINT_VELOCITY_LIMITS_VIOLATION, dq_c, self._inv_dq_max),
            (CARTESIAN_JOINT_VELOCITY_DISCONTINUITY, ddq_c, self._inv_ddq_max),
            (CARTESIAN_JOINT_ACCELERATION_DISCONTINUITY, dddq_c, self._inv_dddq_max),
        )
        for name, values, inv_limit in checks:
            ratio = np.abs(values) * inv_limit
            if ratio.max() > 1.0:
                worst = int(np.argmax(ratio))
                return name, f"joint {worst + 1}: {values[worst]:.6g} ({ratio[worst]:.3g}× limit)"
        worst = int(np.argmax(np.abs(q_next - self._q_mid) - self._q_half))
        return (
            CARTESIAN_JOINT_POSITION_LIMITS_VIOLATION,
            f"joint {worst + 1} would reach {q_next[worst]:.6g} rad",
        )

    def _move_tick(self, twist: np.ndarray) -> RobotState:
        verdict = self._judge_cartesian(twist)
        if verdict is None:
            self._kin.update(self._q_c)
            dq_c = self._kin.joint_velocity_for(
                twist, self.config.damping, self._q_home, self._null_gain()
            )
            verdict = self._judge_joints(dq_c)
        if verdict is not None:
            return self._stop(*verdict)
        self._advance_null_fade()
        self._prev_accel, _ = self._accel_jerk
        self._prev_twist = twist.copy()
        self._prev_ddq_c = self._ddq_c
        self._prev_dq_c = dq_c
        self._q_c = self._q_c + dq_c * CONTROL_PERIOD_S
        return self._advance(dq_c)

    def _null_gain(self) -> float:
        """Null-space gain of this tick: the configured gain times a smoothstep of the fade."""
        x = self._null_progress
        return self.config.nullspace_gain_1_s * x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)

    def _advance_null_fade(self) -> None:
        rate = CONTROL_PERIOD_S / self.config.nullspace_ramp_s
        if self._null_progress < self._null_target:
            self._null_progress = min(self._null_target, self._null_progress + rate)
        elif self._null_progress > self._null_target:
            self._null_progress = max(self._null_target, self._null_progress - rate)

    def _brake_tick(self) -> RobotState:
        return self._advance(np.zeros(7), check_reflex=False)

    def _advance(self, dq_c: np.ndarray, check_reflex: bool = True) -> RobotState:
        """Integrate the measured joints one tick toward `dq_c`, measure, advance the clock."""
        self._dq += self._alpha * (dq_c - self._dq)
        self._q = self._q + self._dq * CONTROL_PERIOD_S
        self._time_ns += CONTROL_PERIOD_NS
        self._kin.update(self._q)
        velocity = self._kin.jacobian()[:3] @ self._dq
        accel = (velocity - self._ee_velocity) * 1000.0
        self._ee_velocity = velocity
        self._state = self._measure(accel)
        if check_reflex and self._mode == MODE_MOVE:
            over = np.abs(self._state.wrench_ext_base) > self._thresholds
            if over.any():
                axis = int(np.argmax(over))
                value = self._state.wrench_ext_base[axis]
                return self._stop(
                    CARTESIAN_REFLEX,
                    f"wrench axis {axis} = {value:.4g} above {self._thresholds[axis]:.4g}",
                    advance=False,
                )
        return self._state

    def _stop(self, name: str, detail: str, advance: bool = True) -> RobotState:
        """Stop the motion with Franka error `name`; the robot brakes; raise RobotError."""
        self._error = name
        self._mode = MODE_REFLEX
        self._q_c = self._q.copy()
        if advance:  # the tick still happens: the robot starts braking
            self._brake_tick()
        self._state = self._with_mode(self._state)
        raise RobotError(name, detail, self._state)

    # --- measurement ---------------------------------------------------------------------------

    def _measure(self, ee_accel_base: np.ndarray) -> RobotState:
        """State from the kinematics at the measured q (`update` already done)."""
        position, quat = self._kin.ee_position_and_quaternion()  # quat: x, y, z, w
        if self._user_profile is not None:
            user = np.asarray(self._user_profile(self._time_ns / 1e9), dtype=float)
            if user.shape != (6,) or not np.all(np.isfinite(user)):
                raise ValueError(f"user wrench profile returned {user!r}, want 6 finite values")
        else:
            user = self._user_wrench
        wrench = self._offsets.offset(self._q) - user
        wrench += self._rng.standard_normal(6) * self._noise_std
        wrench[:3] += self.config.mass_kg * ee_accel_base
        return RobotState(
            time_ns=self._time_ns,
            q_rad=read_only_copy(self._q),
            dq_rad_s=read_only_copy(self._dq),
            # fresh arrays of this tick: frozen in place, no copy
            position_base_m=read_only_in_place(position),
            orientation_base_xyzw=read_only_in_place(quat),
            wrench_ext_base=read_only_in_place(wrench),
            robot_mode=self._mode,
            error=self._error,
            control_command_success_rate=self._arrived_sum / SUCCESS_RATE_WINDOW,
            q_d_rad=read_only_copy(self._q_c),
        )

    def _with_mode(self, state: RobotState) -> RobotState:
        return replace(state, robot_mode=self._mode, error=self._error)


