"""libfranka's robot state (either binding) → RobotState: pose, wrench, mode, error names."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pylibfranka
import pytest
from panda_py import libfranka as panda_libfranka

from exucobot_bridge.frames.rotation import quaternion_xyzw
from exucobot_bridge.robot.libfranka_state import (
    error_names,
    mode_name,
    robot_state,
    time_ns,
)


def rotation_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Errors:
    def __init__(self, *names: str) -> None:
        self._names = names
        for n in names:
            setattr(self, n, True)

    def __bool__(self) -> bool:
        return bool(self._names)


def raw_state(**overrides: object) -> SimpleNamespace:
    pose = np.eye(4)
    pose[:3, :3] = rotation_z(0.3)
    pose[:3, 3] = [0.5, -0.1, 0.4]
    fields = dict(q=[0.1] * 7, dq=[0.0] * 7, O_T_EE=pose.flatten(order="F").tolist(),
                  O_F_ext_hat_K=[-5.0, 0.0, 1.0, 0.0, 0.2, 0.0], robot_mode="Move",
                  current_errors=Errors(), last_motion_errors=Errors(),
                  control_command_success_rate=0.97,
                  time=SimpleNamespace(to_sec=lambda: 12.345))
    fields.update(overrides)
    return SimpleNamespace(**fields)


def test_pose_is_read_column_major_and_the_wrench_passes_unchanged():
    state = robot_state(raw_state())
    np.testing.assert_allclose(state.position_base_m, [0.5, -0.1, 0.4])
    np.testing.assert_allclose(state.orientation_base_xyzw,
                               [0.0, 0.0, np.sin(0.15), np.cos(0.15)], atol=1e-12)
    np.testing.assert_allclose(state.wrench_ext_base, [-5.0, 0.0, 1.0, 0.0, 0.2, 0.0])
    assert state.time_ns == 12_345_000_000 and state.robot_mode == "move"
    assert state.error is None and state.control_command_success_rate == pytest.approx(0.97)
    assert not state.q_rad.flags.writeable


@pytest.mark.parametrize("angle", [0.0, 1.0, 3.1, -2.5])
def test_quaternion_round_trips_through_the_rotation_matrix(angle):
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rotation = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    x, y, z, w = quaternion_xyzw(rotation)
    back = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(back, rotation, atol=1e-12)
    assert w >= 0.0


def test_both_bindings_mode_names_map_to_the_same_modes():
    assert mode_name(pylibfranka.RobotMode.Move) == "move"
    assert mode_name(panda_libfranka.RobotMode.kMove) == "move"
    assert mode_name(pylibfranka.RobotMode.Reflex) == "reflex"
    assert mode_name(panda_libfranka.RobotMode.kIdle) == "idle"
    assert mode_name(pylibfranka.RobotMode.UserStopped) == "user_stopped"
    assert mode_name(pylibfranka.RobotMode.Guiding) == "other"


def test_error_names_come_from_the_flags_and_the_reflex_takes_the_last_motion_error():
    assert error_names(pylibfranka.Errors()) == [] and error_names(None) == []
    assert error_names(Errors("joint_reflex", "cartesian_reflex")) == ["cartesian_reflex",
                                                                       "joint_reflex"]
    reflex = raw_state(robot_mode="Reflex", last_motion_errors=Errors("cartesian_reflex"))
    assert robot_state(reflex).error == "cartesian_reflex"
    assert robot_state(raw_state(), error="communication_constraints_violation").error == \
        "communication_constraints_violation"


def test_durations_of_both_bindings_become_integer_nanoseconds():
    assert time_ns(panda_libfranka.Duration(1234)) == 1_234_000_000
    assert time_ns(SimpleNamespace(to_sec=lambda: 0.0010000004)) == 1_000_000


def test_the_commanded_joints_are_read_where_the_binding_has_them():
    state = robot_state(raw_state(q_d=[0.2] * 7))
    assert state.q_d_rad is not None and state.q_d_rad.tolist() == [0.2] * 7
    assert state.commanded_q_rad.tolist() == [0.2] * 7 and state.q_rad.tolist() == [0.1] * 7
    older = robot_state(raw_state())  # a binding without q_d: the measured joints stand in
    assert older.q_d_rad is None and older.commanded_q_rad.tolist() == [0.1] * 7
