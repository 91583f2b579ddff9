from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames import MbsBaseMapping


def rotation_z(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_x(angle_rad: float) -> np.ndarray:
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def test_uip_start_position_maps_onto_the_robot_start_position():
    # thesis §3.3.1: UIP at MBS [0, 0, -l], end-effector at RB [0.4, 0, 0.1]
    mapping = MbsBaseMapping.from_start_pose([0.4, 0.0, 0.1], [0.0, 0.0, -0.5])
    np.testing.assert_allclose(mapping.position_to_base([0.0, 0.0, -0.5]), [0.4, 0.0, 0.1])
    np.testing.assert_allclose(mapping.position_to_base([0.0, 0.1, -0.5]), [0.4, 0.1, 0.1])


def test_velocity_and_acceleration_are_rotated_but_not_offset():
    rotation = rotation_z(np.pi / 2)
    mapping = MbsBaseMapping.from_start_pose([0.4, 0.0, 0.1], [0.0, 0.0, -0.5], rotation)
    motion = mapping.motion_to_base([0.0, 0.0, -0.5], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0])
    np.testing.assert_allclose(motion.position_base_m, [0.4, 0.0, 0.1], atol=1e-12)
    np.testing.assert_allclose(motion.velocity_base_m_s, [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(motion.acceleration_base_m_s2, [-2.0, 0.0, 0.0], atol=1e-12)


def test_force_in_base_frame_maps_back_with_the_inverse_rotation():
    rotation = rotation_z(np.pi / 2)
    mapping = MbsBaseMapping.from_start_pose([0.4, 0.0, 0.1], [0.0, 0.0, -0.5], rotation)
    force_base = np.array([0.0, 5.0, 0.0])
    force_mbs = mapping.vector_to_mbs(force_base)
    np.testing.assert_allclose(force_mbs, [5.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(mapping.vector_to_base(force_mbs), force_base, atol=1e-12)


@given(
    angle_z=st.floats(-np.pi, np.pi),
    angle_x=st.floats(-np.pi, np.pi),
    point=st.tuples(*[st.floats(-2.0, 2.0)] * 3),
)
def test_position_mapping_round_trips_for_any_rotation(angle_z, angle_x, point):
    rotation = rotation_z(angle_z) @ rotation_x(angle_x)
    mapping = MbsBaseMapping.from_start_pose([0.4, -0.2, 0.3], [0.1, 0.0, -0.5], rotation)
    np.testing.assert_allclose(
        mapping.position_to_mbs(mapping.position_to_base(point)), point, atol=1e-12
    )


def test_a_reflection_is_rejected_naming_the_rotation():
    with pytest.raises(ConfigError, match=r"rotation_base_from_mbs.*reflection"):
        MbsBaseMapping.from_start_pose([0, 0, 0], [0, 0, 0], np.diag([1.0, 1.0, -1.0]))


def test_a_non_orthonormal_matrix_is_rejected():
    with pytest.raises(ConfigError, match="not orthonormal"):
        MbsBaseMapping.from_start_pose([0, 0, 0], [0, 0, 0], 2.0 * np.eye(3))


def test_a_start_position_with_nan_is_rejected_naming_it():
    with pytest.raises(ConfigError, match="start_position_base_m"):
        MbsBaseMapping.from_start_pose([np.nan, 0, 0], [0, 0, 0])
