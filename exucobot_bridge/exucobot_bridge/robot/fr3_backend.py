"""The FR3 through pylibfranka (libfranka >= 0.15), driven step by step: the external control loop.

`start()` opens a Cartesian velocity motion (`start_cartesian_velocity_control(JointImpedance)`)
and reads the first state; each `step(twist)` writes one `CartesianVelocities` command and reads
the next state — `readOnce` blocks until the robot's next 1 ms tick, so the robot's clock paces
the loop. `finish()` ramps the command to rest within the Cartesian limits (stop_ramp.py), then
sends the last command with `motion_finished`. A `ControlException` (the robot stopped the
motion: a reflex, a rejected command, lost packets) becomes `RobotError` named after the Franka
error; afterwards `step` only reads the state (commands are not sent) until `recover()`.

Works against the real FR3 and against franky-sim (a libfranka-protocol simulator, server
version 10), which has no collision detection and reports no external wrench.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exucobot_bridge.robot.backend import (
    CONTROL_PERIOD_S,
    RobotConnectionError,
    RobotError,
    RobotState,
)
from exucobot_bridge.robot.fci_probe import probe_fci
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.libfranka_state import error_names, robot_state
from exucobot_bridge.robot.stop_ramp import stop_ramp
from exucobot_bridge.trajectory.limit_profiles import FR3, LimitProfile


class Fr3Backend:
    """`RobotBackend` for the FR3 over pylibfranka; connects on construction."""

    def __init__(self, config: FrankaConfig, limits: LimitProfile = FR3,
                 library: Any = None) -> None:
        ip = config.require_ip("fr3")
        if library is None:  # a real robot (or franky-sim): ask its port first
            probe_fci(ip, "FR3")
            import pylibfranka as library
        self._lib = library
        self.config = config
        self.limits = limits
        realtime = (library.RealtimeConfig.kEnforce if config.realtime_config == "enforce"
                    else library.RealtimeConfig.kIgnore)
        try:
            self._robot = library.Robot(ip, realtime)
            self._robot.set_collision_behavior(
                list(config.joint_torque_thresholds_nm), list(config.joint_torque_thresholds_nm),
                config.cartesian_thresholds, config.cartesian_thresholds)
        except Exception as exc:  # NetworkException, RealtimeException, IncompatibleVersion...
            raise RobotConnectionError(
                f"cannot connect to the FR3 at {ip}: {type(exc).__name__}: {exc}") from exc
        self._control: Any = None
        self._prev_twist = np.zeros(6)
        self._prev_accel = np.zeros(6)
        self._error: str | None = None
        self._state = robot_state(self._robot.read_once())

    @property
    def state(self) -> RobotState:
        return self._state

    # --- RobotBackend --------------------------------------------------------------------------
    def start(self) -> RobotState:
        if self._control is not None:
            return self._state
        try:
            self._control = self._robot.start_cartesian_velocity_control(
                self._lib.ControllerMode.JointImpedance)
            state, _ = self._control.readOnce()
        except Exception as exc:
            self._control = None
            raise self._as_robot_error(exc) from exc
        self._prev_twist[:] = 0.0
        self._prev_accel[:] = 0.0
        self._error = None
        self._state = robot_state(state)
        return self._state

    def step(self, twist_base: np.ndarray) -> RobotState:
        if self._control is None:  # after an error (or before start): read only
            try:
                self._state = robot_state(self._robot.read_once(), self._error)
            except Exception as exc:  # the connection went with the motion: say which error
                raise RobotError(self._error or type(exc).__name__,
                                 f"reading the robot after {self._error or 'no motion'} "
                                 f"failed: {exc}", self._state) from exc
            return self._state
        twist = np.asarray(twist_base, dtype=float)
        if twist.shape != (6,):
            raise ValueError(f"twist_base must have shape (6,), got {twist.shape}")
        self._write_read(twist, finished=False)
        return self._state

    def finish(self) -> RobotState:
        if self._control is None:
            return self._state
        for twist in stop_ramp(self._prev_twist, self._prev_accel, self.limits,
                               CONTROL_PERIOD_S)[:-1]:
            self._write_read(twist, finished=False)
        zero = np.zeros(6)
        command = self._lib.CartesianVelocities(zero.tolist())
        command.motion_finished = True
        try:
            self._control.writeOnce(command)
        except Exception as exc:
            self._control = None
            raise self._as_robot_error(exc) from exc
        self._control = None
        self._state = robot_state(self._robot.read_once())
        return self._state

    def recover(self) -> RobotState:
        self._control = None
        try:
            self._robot.automatic_error_recovery()
        except Exception as exc:
            raise self._as_robot_error(exc) from exc
        self._error = None
        self._state = robot_state(self._robot.read_once())
        return self._state

    def close(self) -> None:
        """Drop the connection (a running motion is stopped by the robot: do finish() first)."""
        self._control = None
        self._robot = None

    # --- internals -----------------------------------------------------------------------------
    def _write_read(self, twist: np.ndarray, finished: bool) -> None:
        command = self._lib.CartesianVelocities(twist.tolist())
        try:
            self._control.writeOnce(command)
            state, _ = self._control.readOnce()
        except Exception as exc:
            self._control = None
            raise self._as_robot_error(exc) from exc
        self._prev_accel = (twist - self._prev_twist) / CONTROL_PERIOD_S
        self._prev_twist = twist.copy()
        self._state = robot_state(state)

    def _as_robot_error(self, exc: Exception) -> RobotError:
        """The motion ended with `exc`: read the robot's state and name the error."""
        try:
            raw = self._robot.read_once()
            names = error_names(raw.last_motion_errors) or error_names(raw.current_errors)
        except Exception:  # the connection itself is gone
            raw, names = None, []
        name = names[0] if names else type(exc).__name__
        self._error = name
        state = robot_state(raw, name) if raw is not None else self._state
        self._state = state
        return RobotError(name, str(exc), state)
