"""FrankaConfig validation and the limit profile that follows the backend."""

from __future__ import annotations

import pytest

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.loop.loop_config import LoopConfig, envelope_profile, robot_limits
from exucobot_bridge.robot.franka_config import FrankaConfig
from exucobot_bridge.robot.mock_panda import MockPandaConfig
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA


def test_defaults_are_the_thesis_collision_thresholds():
    config = FrankaConfig()
    assert config.cartesian_thresholds == [40.0, 40.0, 40.0, 50.0, 50.0, 50.0]
    assert config.realtime_config == "enforce" and not config.simulated_user_wrench


@pytest.mark.parametrize(("field", "value", "named"), [
    ("realtime_config", "sometimes", "unknown realtime_config 'sometimes'; choose one of"),
    ("collision_force_threshold_n", 0.0, "collision_force_threshold_n"),
    ("collision_torque_threshold_nm", float("nan"), "collision_torque_threshold_nm"),
    ("joint_torque_thresholds_nm", (1.0,) * 6, "joint_torque_thresholds_nm"),
])
def test_bad_values_are_refused_by_name(field, value, named):
    with pytest.raises(ConfigError, match=named):
        FrankaConfig(**{field: value})


def test_a_real_backend_without_an_address_names_the_parameter():
    with pytest.raises(ConfigError, match=r"backend 'fr3' needs franka\.robot_ip"):
        FrankaConfig().require_ip("fr3")
    assert FrankaConfig(robot_ip=" 172.16.0.2 ").require_ip("panda") == "172.16.0.2"


def test_limit_profile_follows_the_backend_and_the_envelope_narrows_it():
    assert robot_limits(LoopConfig(backend="fr3")) is FR3
    assert robot_limits(LoopConfig(backend="panda")) is PANDA
    assert robot_limits(LoopConfig(backend="mock", mock=MockPandaConfig(limits=FR3))) is FR3
    fr3 = envelope_profile(LoopConfig(backend="fr3"))
    assert fr3 == FR3  # no caps: the robot's own Cartesian limits (the joint map does the rest)
    capped = envelope_profile(LoopConfig(backend="fr3", envelope_velocity_m_s=0.5))
    assert capped.translation_velocity_m_s == 0.5 and capped.joints == FR3.joints
    assert capped.translation_acceleration_m_s2 == FR3.translation_acceleration_m_s2
    assert capped.rotation_jerk_rad_s3 == FR3.rotation_jerk_rad_s3


def test_loop_nice_is_bounded():
    with pytest.raises(ConfigError, match="loop_nice"):
        LoopConfig(loop_nice=-40)
