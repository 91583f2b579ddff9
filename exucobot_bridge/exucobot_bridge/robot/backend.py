"""The interfaces of the robot backends: mock Panda, FR3 (pylibfranka), Panda (panda-py).

Two ways a robot can be driven at 1 kHz with a Cartesian velocity command in the base frame:

- `RobotBackend` (mock, fr3): the caller steps it, one 1 ms tick per `step`, and gets the state
  of the next tick. A real robot's `step` blocks until its next tick (pylibfranka's external
  control loop: writeOnce, readOnce); the mock advances its own simulated clock.
- `CallbackRobotBackend` (panda): the robot's library owns the loop and calls back once per tick
  (panda-py / libfranka 0.9 `control_cartesian_velocity(callback)`); `run_motion` blocks for the
  whole motion.

Both answer with `RobotState`. Nothing here reads a wall clock.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from exucobot_bridge.errors import ExucobotBridgeError

CONTROL_PERIOD_NS = 1_000_000
CONTROL_PERIOD_S = 1e-3

# Robot modes, as franka::RobotMode names them (lower case).
MODE_IDLE = "idle"
MODE_MOVE = "move"
MODE_REFLEX = "reflex"

# Franka error names (franka::Errors members) the backends report.
CARTESIAN_VELOCITY_LIMITS_VIOLATION = "cartesian_motion_generator_velocity_limits_violation"
CARTESIAN_VELOCITY_DISCONTINUITY = "cartesian_motion_generator_velocity_discontinuity"
CARTESIAN_ACCELERATION_DISCONTINUITY = "cartesian_motion_generator_acceleration_discontinuity"
CARTESIAN_JOINT_POSITION_LIMITS_VIOLATION = (
    "cartesian_motion_generator_joint_position_limits_violation"
)
CARTESIAN_JOINT_VELOCITY_LIMITS_VIOLATION = (
    "cartesian_motion_generator_joint_velocity_limits_violation"
)
CARTESIAN_JOINT_VELOCITY_DISCONTINUITY = "cartesian_motion_generator_joint_velocity_discontinuity"
CARTESIAN_JOINT_ACCELERATION_DISCONTINUITY = (
    "cartesian_motion_generator_joint_acceleration_discontinuity"
)
JOINT_POSITION_LIMITS_VIOLATION = "joint_position_limits_violation"
CARTESIAN_REFLEX = "cartesian_reflex"

FRANKA_ERROR_NAMES = (
    CARTESIAN_VELOCITY_LIMITS_VIOLATION,
    CARTESIAN_VELOCITY_DISCONTINUITY,
    CARTESIAN_ACCELERATION_DISCONTINUITY,
    CARTESIAN_JOINT_POSITION_LIMITS_VIOLATION,
    CARTESIAN_JOINT_VELOCITY_LIMITS_VIOLATION,
    CARTESIAN_JOINT_VELOCITY_DISCONTINUITY,
    CARTESIAN_JOINT_ACCELERATION_DISCONTINUITY,
    JOINT_POSITION_LIMITS_VIOLATION,
    CARTESIAN_REFLEX,
)


class RobotError(ExucobotBridgeError):
    """The robot stopped the motion with a Franka error (reflex or command rejected).

    Attributes:
        error_name: the franka::Errors member, e.g. 'cartesian_reflex'.
        state: the robot state at the tick of the error (its `error` is `error_name`), or None.
    """

    def __init__(self, error_name: str, detail: str = "", state: RobotState | None = None) -> None:
        message = error_name if not detail else f"{error_name}: {detail}"
        super().__init__(message)
        self.error_name = error_name
        self.state = state


class RobotConnectionError(ExucobotBridgeError):
    """The robot (or simulator) cannot be reached or refused the connection; names the address."""


class RobotStateError(ExucobotBridgeError):
    """A backend method was called in a state that does not allow it (e.g. step before start)."""


@dataclass(frozen=True)
class RobotState:
    """The robot's state at one control tick (arrays are read-only copies).

    Attributes:
        time_ns: robot clock at this tick, ns.
        q_rad: (7,) measured joint positions, rad.
        dq_rad_s: (7,) measured joint velocities, rad/s.
        position_base_m: (3,) measured EE position in the base frame, m.
        orientation_base_xyzw: (4,) measured EE orientation in the base frame, quaternion xyzw.
        wrench_ext_base: (6,) estimated external wrench [f_x, f_y, f_z, τ_x, τ_y, τ_z], N and N·m,
            in the base frame, Franka's O_F_ext_hat_K convention: the effort the robot applies to
            compensate, i.e. minus the wrench the user exerts on the EE.
        robot_mode: 'idle', 'move' or 'reflex'.
        error: the Franka error name that stopped the motion, or None.
        control_command_success_rate: fraction of recent commands that arrived in time, 0..1.
        q_d_rad: (7,) commanded joint positions, rad (libfranka's q_d): the configuration at
            which the robot resolves a Cartesian command into joint motion, which the measured
            one lags while moving. The measured joints where a robot does not report it.
    """

    time_ns: int
    q_rad: np.ndarray
    dq_rad_s: np.ndarray
    position_base_m: np.ndarray
    orientation_base_xyzw: np.ndarray
    wrench_ext_base: np.ndarray
    robot_mode: str
    error: str | None
    control_command_success_rate: float
    q_d_rad: np.ndarray | None = None

    @property
    def commanded_q_rad(self) -> np.ndarray:
        """`q_d_rad`, or the measured joints where the robot does not report it."""
        return self.q_rad if self.q_d_rad is None else self.q_d_rad


@runtime_checkable
class RobotBackend(Protocol):
    """One robot, driven by Cartesian velocity commands at 1 kHz."""

    def start(self) -> RobotState:
        """Begin a Cartesian velocity motion from rest; returns the state at the first tick."""
        ...

    def step(self, twist_base: np.ndarray) -> RobotState:
        """Command one tick's twist (6,) [v (m/s), ω (rad/s)] in the base frame and advance one
        1 ms tick. Raises RobotError on the tick the robot stops the motion; afterwards commands
        are ignored (the state carries the error) until `recover()`.
        """
        ...

    def finish(self) -> RobotState:
        """Decelerate to rest within the limits, then end the motion (motion_finished)."""
        ...

    def recover(self) -> RobotState:
        """Clear a reflex error (franka::Robot::automaticErrorRecovery); the robot is idle after."""
        ...


class MotionCommand(NamedTuple):
    """What the control loop answers a callback-driven robot at one tick.

    twist_base: (6,) [v (m/s), ω (rad/s)] in the base frame. finished: this is the last command
    of the motion (libfranka's motion_finished); the twist is then zero.
    """

    twist_base: np.ndarray
    finished: bool


MotionCallback = Callable[[RobotState], MotionCommand]


@runtime_checkable
class CallbackRobotBackend(Protocol):
    """One robot whose library runs the 1 kHz loop and calls back every tick."""

    def start(self) -> RobotState:
        """Read the robot's current state (no motion yet; `run_motion` starts it)."""
        ...

    def run_motion(self, on_tick: MotionCallback) -> RobotState:
        """Run one Cartesian velocity motion: call `on_tick(state)` every 1 ms tick and command
        its twist, until it answers `finished`. Returns the state after the motion ended;
        raises RobotError when the robot stops the motion with an error."""
        ...

    def read(self) -> RobotState:
        """The robot's state outside a motion (blocks until the robot's next state packet)."""
        ...

    def recover(self) -> RobotState:
        """Clear a reflex error (franka::Robot::automaticErrorRecovery); the robot is idle after."""
        ...
