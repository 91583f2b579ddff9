"""The Panda (FER) through panda-py's bundled libfranka 0.9.2, driven by libfranka's callback.

A Panda runs only libfranka < 0.10, whose only motion interface is the callback:
`Robot.control_cartesian_velocity(callback, controller_mode, limit_rate, cutoff_frequency)`
blocks for the whole motion and calls `callback(robot_state, duration)` once per 1 ms tick; the
callback returns the `CartesianVelocities` of that tick, wrapped in `motion_finished(...)` to end
the motion. A robot error raises out of `control_cartesian_velocity` (panda-py translates
franka::ControlException to RuntimeError); `robot.read_once()` then shows the error.

libfranka's rate limiter stays off (`limit_rate=False`): the streamer already keeps every
command within the limits, and a second limiter would only add lag. The 100 Hz low-pass
(`cutoff_frequency`) stays at libfranka's default.

No simulator speaks libfranka 0.9's protocol (franky-sim speaks version 10 and panda-py's 0.9.2
rejects it, "libfranka: incorrect object size"), so this backend is tested against a fake robot
that honours the callback contract (test/hardware/panda_fake.py).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exucobot_bridge.robot.backend import (
    MotionCallback,
    RobotConnectionError,
    RobotError,
    RobotState,
)
from exucobot_bridge.robot.fci_probe import probe_fci
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.libfranka_state import error_names, robot_state

LIBFRANKA_CUTOFF_HZ = 100.0


def _panda_library() -> Any:
    import panda_py.libfranka as library

    return library


class PandaBackend:
    """`CallbackRobotBackend` for the Panda over panda-py; connects on construction.

    library: the module providing `Robot`, `RealtimeConfig`, `ControllerMode`,
    `CartesianVelocities` and `motion_finished` (panda_py.libfranka; a fake in tests).
    """

    def __init__(self, config: FrankaConfig, library: Any = None) -> None:
        ip = config.require_ip("panda")
        if library is None:  # a real robot: ask its port first
            probe_fci(ip, "Panda")
        self._lib = library if library is not None else _panda_library()
        self.config = config
        realtime = (self._lib.RealtimeConfig.kEnforce if config.realtime_config == "enforce"
                    else self._lib.RealtimeConfig.kIgnore)
        try:
            self._robot = self._lib.Robot(ip, realtime)
            self._robot.set_collision_behavior(
                list(config.joint_torque_thresholds_nm), list(config.joint_torque_thresholds_nm),
                config.cartesian_thresholds, config.cartesian_thresholds)
        except Exception as exc:
            raise RobotConnectionError(
                f"cannot connect to the Panda at {ip}: {type(exc).__name__}: {exc}") from exc
        self._error: str | None = None
        self._state = robot_state(self._robot.read_once())

    @property
    def state(self) -> RobotState:
        return self._state

    def start(self) -> RobotState:
        return self.read()

    def read(self) -> RobotState:
        self._state = robot_state(self._robot.read_once(), self._error)
        return self._state

    def run_motion(self, on_tick: MotionCallback) -> RobotState:
        lib = self._lib

        def callback(raw: Any, _duration: Any) -> Any:
            self._state = robot_state(raw)
            command = on_tick(self._state)
            velocities = lib.CartesianVelocities(np.asarray(command.twist_base).tolist())
            return lib.motion_finished(velocities) if command.finished else velocities

        try:
            self._robot.control_cartesian_velocity(
                callback, lib.ControllerMode.kJointImpedance, False, LIBFRANKA_CUTOFF_HZ)
        except Exception as exc:  # franka::ControlException / NetworkException (RuntimeError)
            raise self._as_robot_error(exc) from exc
        return self.read()

    def recover(self) -> RobotState:
        try:
            self._robot.automatic_error_recovery()
        except Exception as exc:
            raise self._as_robot_error(exc) from exc
        self._error = None
        return self.read()

    def close(self) -> None:
        self._robot = None

    def _as_robot_error(self, exc: Exception) -> RobotError:
        try:
            raw = self._robot.read_once()
            names = error_names(raw.last_motion_errors) or error_names(raw.current_errors)
        except Exception:
            raw, names = None, []
        name = names[0] if names else type(exc).__name__
        self._error = name
        self._state = robot_state(raw, name) if raw is not None else self._state
        return RobotError(name, str(exc), self._state)
