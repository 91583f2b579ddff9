"""translation_envelope: no direction within the bound moves a joint beyond its limit, the bound
is tight (one direction reaches a joint's limit), and the Cartesian limits cap it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_bridge.kinematics.translation_envelope import translation_envelope
from exucobot_bridge.trajectory.limit_profiles import FR3, PANDA

KIN = PandaKinematics()
DAMPING = 1e-3


def joint_rates(q_rad: np.ndarray, translation_base: np.ndarray) -> np.ndarray:
    """What the mock Panda does with a translation command: dq = J⁺ [v; 0] (no null-space)."""
    KIN.update(q_rad)
    return np.asarray(KIN.joint_velocity_for(np.concatenate([translation_base, np.zeros(3)]),
                                             DAMPING))


def near_ready(offsets: list[float]) -> np.ndarray:
    return READY_Q_RAD + np.asarray(offsets)


@settings(max_examples=60, deadline=None)
@given(offsets=st.lists(st.floats(-0.4, 0.4), min_size=7, max_size=7),
       direction=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
           lambda d: np.linalg.norm(d) > 1e-3))
def test_no_direction_within_the_envelope_exceeds_a_joint_limit(offsets, direction) -> None:
    q = near_ready(offsets)
    KIN.update(q)
    envelope = translation_envelope(KIN, PANDA, DAMPING)
    unit = np.asarray(direction) / np.linalg.norm(direction)
    joints = PANDA.joints
    for norm, limits in ((envelope.velocity_m_s, joints.dq_max_rad_s),
                         (envelope.acceleration_m_s2, joints.ddq_max_rad_s2),
                         (envelope.jerk_m_s3, joints.dddq_max_rad_s3)):
        ratio = np.abs(joint_rates(q, norm * unit)) / np.asarray(limits)
        assert ratio.max() <= 1.0 + 1e-9, (norm, ratio)


@pytest.mark.parametrize("profile", [PANDA, FR3], ids=["panda", "fr3"])
def test_the_worst_direction_reaches_the_limiting_joints_limit(profile) -> None:
    KIN.update(READY_Q_RAD)
    envelope = translation_envelope(KIN, profile, DAMPING)
    assert envelope.limiting_joint > 0
    j = envelope.limiting_joint - 1
    row = KIN.damped_pinv(DAMPING)[j, :3]
    worst = envelope.acceleration_m_s2 * row / np.linalg.norm(row)
    ratio = abs(joint_rates(READY_Q_RAD, worst)[j]) / profile.joints.ddq_max_rad_s2[j]
    assert ratio == pytest.approx(1.0, rel=1e-9)


def test_each_axis_alone_allows_at_least_the_worst_direction_and_reaches_a_limit() -> None:
    KIN.update(READY_Q_RAD)
    envelope = translation_envelope(KIN, PANDA, DAMPING)
    ddq = np.asarray(PANDA.joints.ddq_max_rad_s2)
    for axis, bound in enumerate(envelope.axis_acceleration_m_s2):
        assert bound >= envelope.acceleration_m_s2
        command = np.zeros(3)
        command[axis] = bound
        assert (np.abs(joint_rates(READY_Q_RAD, command)) / ddq).max() == pytest.approx(
            1.0, rel=1e-9)


def test_the_robots_cartesian_limits_cap_the_envelope() -> None:
    KIN.update(READY_Q_RAD)
    tight = replace(PANDA, translation_velocity_m_s=0.1, translation_acceleration_m_s2=1.0,
                    translation_jerk_m_s3=100.0)
    envelope = translation_envelope(KIN, tight, DAMPING)
    assert (envelope.velocity_m_s, envelope.acceleration_m_s2, envelope.jerk_m_s3) == (
        0.1, 1.0, 100.0)
    assert envelope.limiting_joint == 0
    assert envelope.axis_acceleration_m_s2 == (1.0, 1.0, 1.0)
