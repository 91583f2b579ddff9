"""A stand-in for `panda_py.libfranka` that honours panda-py's callback contract over a MockPanda.

Why a fake: a Panda runs only libfranka < 0.10 and no simulator speaks that protocol (franky-sim
speaks server version 10; panda-py's libfranka 0.9.2 rejects it with "libfranka: incorrect
object size"). The contract reproduced here, from libfranka 0.9's `Robot::control`:

- `Robot(address, realtime_config)` connects; `read_once()` returns a RobotState.
- `control_cartesian_velocity(callback, controller_mode, limit_rate, cutoff_frequency)` blocks;
  the first call gets the current state and a zero Duration, every later one the state of the
  next 1 ms tick and Duration(1 ms); the callback returns `CartesianVelocities`, and
  `motion_finished(command)` ends the motion after that command — which must be zero twist
  (libfranka otherwise reports a discontinuity). A command the robot would reject, or a push
  above the collision threshold, raises `RuntimeError` (panda-py's ControlException) out of
  `control_cartesian_velocity`, with the error flagged in `last_motion_errors`; afterwards
  `automatic_error_recovery()` clears it.
- A Python exception inside the callback aborts the motion and propagates.

The robot behind it is `MockPanda` (Pinocchio kinematics, the robot's limit judgement,
reflexes), so a command beyond the limits really aborts here — as on the Panda.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from exucobot_bridge.frames.rotation import rotation_from_quaternion_xyzw
from exucobot_bridge.robot.backend import FRANKA_ERROR_NAMES, RobotError
from exucobot_bridge.robot.mock_panda import MockPanda, MockPandaConfig


class RealtimeConfig(enum.Enum):
    kEnforce = 0
    kIgnore = 1


class ControllerMode(enum.Enum):
    kJointImpedance = 0
    kCartesianImpedance = 1


class RobotMode(enum.Enum):
    kOther = 0
    kIdle = 1
    kMove = 2
    kGuiding = 3
    kReflex = 4
    kUserStopped = 5
    kAutomaticErrorRecovery = 6


class Duration:
    def __init__(self, milliseconds: int = 0) -> None:
        self._ms = int(milliseconds)

    def to_msec(self) -> int:
        return self._ms

    def to_sec(self) -> float:
        return self._ms * 1e-3


class Errors:
    """franka::Errors: one boolean member per error name."""

    def __init__(self, names: tuple[str, ...] = ()) -> None:
        for n in FRANKA_ERROR_NAMES:
            setattr(self, n, n in names)
        self._names = names

    def __bool__(self) -> bool:
        return bool(self._names)

    def __repr__(self) -> str:
        return str(list(self._names))


class CartesianVelocities:
    def __init__(self, cartesian_velocities: list[float]) -> None:
        if len(cartesian_velocities) != 6:
            raise TypeError("CartesianVelocities needs 6 values")
        self.O_dP_EE = [float(v) for v in cartesian_velocities]
        self.motion_finished = False


def motion_finished(command: CartesianVelocities) -> CartesianVelocities:
    command.motion_finished = True
    return command


@dataclass
class RobotState:
    q: list[float]
    dq: list[float]
    O_T_EE: list[float]
    O_F_ext_hat_K: list[float]
    robot_mode: RobotMode
    current_errors: Errors
    last_motion_errors: Errors
    control_command_success_rate: float
    time: Duration


@dataclass
class FakeLog:
    """What the fake saw, for the tests."""

    connected_to: str = ""
    collision_behavior: tuple[Any, ...] = ()
    motions: int = 0
    commands: list[np.ndarray] = field(default_factory=list)
    finished_commands: list[np.ndarray] = field(default_factory=list)
    limit_rate: list[bool] = field(default_factory=list)
    aborted: list[str] = field(default_factory=list)


class Robot:
    """One fake Panda; `Robot.mock_config` / `Robot.log` are class-level knobs for the test."""

    mock_config = MockPandaConfig(force_noise_std_n=0.0, torque_noise_std_nm=0.0)
    log = FakeLog()
    refuse = False
    before_tick: Any = None  # test hook: before_tick(robot, tick_index) at every tick

    def __init__(self, franka_address: str, realtime_config: RealtimeConfig =
                 RealtimeConfig.kIgnore, log_size: int = 50) -> None:
        if Robot.refuse:
            raise RuntimeError("libfranka: Connection to FCI refused. Please install FCI "
                               "feature or enable FCI mode in Desk.")
        self.mock = MockPanda(Robot.mock_config)
        self._last_motion_errors: tuple[str, ...] = ()
        Robot.log.connected_to = franka_address

    def set_collision_behavior(self, *thresholds: Any) -> None:
        Robot.log.collision_behavior = thresholds

    def _state(self, mode: RobotMode) -> RobotState:
        s = self.mock.state
        pose = np.eye(4)
        # the mock publishes the pose, not the rotation matrix: rebuild it from the quaternion
        pose[:3, :3] = rotation_from_quaternion_xyzw(s.orientation_base_xyzw)
        pose[:3, 3] = s.position_base_m
        errors = (s.error,) if s.error else ()
        return RobotState(list(s.q_rad), list(s.dq_rad_s), pose.flatten(order="F").tolist(),
                          list(s.wrench_ext_base), mode, Errors(errors),
                          Errors(self._last_motion_errors), 1.0,
                          Duration(s.time_ns // 1_000_000))

    def read_once(self) -> RobotState:
        s = self.mock.state
        mode = {"idle": RobotMode.kIdle, "move": RobotMode.kMove,
                "reflex": RobotMode.kReflex}[s.robot_mode]
        return self._state(mode)

    def automatic_error_recovery(self) -> None:
        self.mock.recover()
        self._last_motion_errors = ()

    def control_cartesian_velocity(self, motion_generator_callback: Any,
                                   controller_mode: ControllerMode =
                                   ControllerMode.kJointImpedance, limit_rate: bool = True,
                                   cutoff_frequency: float = 100.0) -> None:
        if self.mock.state.robot_mode == "reflex":
            raise RuntimeError("libfranka: Move command rejected: robot is in reflex mode")
        Robot.log.motions += 1
        Robot.log.limit_rate.append(limit_rate)
        self.mock.start()
        duration = Duration(0)
        tick = 0
        while True:
            if Robot.before_tick is not None:
                Robot.before_tick(self, tick)
            tick += 1
            command = motion_generator_callback(self._state(RobotMode.kMove), duration)
            twist = np.array(command.O_dP_EE)
            Robot.log.commands.append(twist)
            if command.motion_finished:
                Robot.log.finished_commands.append(twist)
                if np.any(twist != 0.0):
                    self._abort("cartesian_motion_generator_velocity_discontinuity",
                                f"motion_finished with non-zero twist {twist}")
                self.mock.finish()
                return
            try:
                self.mock.step(twist)
            except RobotError as exc:
                self._abort(exc.error_name, str(exc))
            duration = Duration(1)

    def _abort(self, name: str, detail: str) -> None:
        self._last_motion_errors = (name,)
        Robot.log.aborted.append(name)
        raise RuntimeError(f"libfranka: Move command aborted: {detail} [{name}]")
