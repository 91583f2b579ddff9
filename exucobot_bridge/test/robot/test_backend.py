"""The backend interface: state value type, error type, the mock satisfies the protocol."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.robot.backend import (
    CARTESIAN_REFLEX,
    FRANKA_ERROR_NAMES,
    RobotBackend,
    RobotError,
)
from exucobot_bridge.robot.mock_panda import MockPanda


def test_mock_panda_implements_the_robot_backend_protocol() -> None:
    assert isinstance(MockPanda(), RobotBackend)


def test_robot_state_is_immutable_and_its_arrays_are_read_only() -> None:
    state = MockPanda().start()
    with pytest.raises(dataclasses.FrozenInstanceError):
        state.time_ns = 5  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        state.q_rad[0] = 1.0
    assert state.q_rad.shape == (7,)
    assert state.dq_rad_s.shape == (7,)
    assert state.position_base_m.shape == (3,)
    assert state.orientation_base_xyzw.shape == (4,)
    assert np.linalg.norm(state.orientation_base_xyzw) == pytest.approx(1.0)
    assert state.wrench_ext_base.shape == (6,)


def test_robot_error_carries_the_franka_error_name_and_is_a_bridge_error() -> None:
    error = RobotError(CARTESIAN_REFLEX, "force x 45 N")
    assert isinstance(error, ExucobotBridgeError)
    assert error.error_name == "cartesian_reflex"
    assert str(error) == "cartesian_reflex: force x 45 N"


def test_error_names_are_franka_errors_members() -> None:
    # franka::Errors member names are lower snake case; every name is unique
    assert len(set(FRANKA_ERROR_NAMES)) == len(FRANKA_ERROR_NAMES)
    assert all(name == name.lower() and " " not in name for name in FRANKA_ERROR_NAMES)
