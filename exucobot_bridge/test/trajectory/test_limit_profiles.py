from __future__ import annotations

import dataclasses

import pytest

from exucobot_bridge.errors import ExucobotBridgeError
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA, profile_for


def test_profile_for_finds_panda_and_fr3_case_insensitively():
    assert profile_for("Panda") is PANDA
    assert profile_for(" fr3 ") is FR3


def test_unknown_robot_names_the_valid_choices():
    with pytest.raises(
        ExucobotBridgeError, match=r"unknown robot 'fr4'; choose one of: fr3, panda"
    ):
        profile_for("fr4")


def test_profiles_are_immutable():
    with pytest.raises(dataclasses.FrozenInstanceError):
        PANDA.translation_velocity_m_s = 10.0  # type: ignore[misc]


def test_panda_values_match_the_franka_control_parameter_table():
    assert (
        PANDA.translation_velocity_m_s,
        PANDA.translation_acceleration_m_s2,
        PANDA.translation_jerk_m_s3,
    ) == (1.7, 13.0, 6500.0)
    assert (
        PANDA.rotation_velocity_rad_s,
        PANDA.rotation_acceleration_rad_s2,
        PANDA.rotation_jerk_rad_s3,
    ) == (2.5, 25.0, 12500.0)
    assert PANDA.joints.dq_max_rad_s == (2.175,) * 4 + (2.61,) * 3
    assert PANDA.joints.ddq_max_rad_s2 == (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)
    assert PANDA.joints.q_max_rad[3] == -0.0698


def test_joint_ranges_are_ordered_for_both_robots():
    for profile in (PANDA, FR3):
        j = profile.joints
        for values in (
            j.q_min_rad,
            j.q_max_rad,
            j.dq_max_rad_s,
            j.ddq_max_rad_s2,
            j.dddq_max_rad_s3,
        ):
            assert len(values) == 7
        assert all(lo < hi for lo, hi in zip(j.q_min_rad, j.q_max_rad, strict=True))
    assert FR3.translation_velocity_m_s == 3.0
