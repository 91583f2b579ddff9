"""The interface every robot backend implements (mock Panda; later panda-py and pylibfranka).

A backend is driven one 1 ms control tick at a time with a Cartesian velocity command in the robot
base frame and answers with the robot's state at that tick. A real robot's `step` blocks until its
next tick; the mock advances its own simulated clock. Nothing here reads a wall clock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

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
