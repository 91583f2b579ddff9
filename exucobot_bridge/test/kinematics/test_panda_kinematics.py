"""PandaKinematics against Franka's published DH parameters, finite differences and the limits."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.kinematics.panda_kinematics import (
    READY_Q_RAD,
    KinematicsError,
    PandaKinematics,
    find_panda_urdf,
)
from exucobot_bridge.trajectory.limit_profiles import PANDA

# Franka's published modified (Craig) DH parameters (frankaemika docs, "Robot and interface
# specifications"): a_{i-1}, d_i, alpha_{i-1} for joints 1..7, then the flange (d = 0.107).
DH_A = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088]
DH_D = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0]
DH_ALPHA = [0.0, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2]
FLANGE_D = 0.107


def craig_transform(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Modified DH: Rot_x(alpha) Trans_x(a) Rot_z(theta) Trans_z(d)."""
    ca, sa, ct, st_ = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st_, 0.0, a],
            [st_ * ca, ct * ca, -sa, -d * sa],
            [st_ * sa, ct * sa, ca, d * ca],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def dh_flange(q: np.ndarray, ee_offset_m: float = 0.0) -> np.ndarray:
    """4x4 pose of the flange (plus an offset along its z) from the DH table, plain numpy."""
    pose = np.eye(4)
    for i in range(7):
        pose = pose @ craig_transform(DH_A[i], DH_D[i], DH_ALPHA[i], q[i])
    return pose @ craig_transform(0.0, FLANGE_D + ee_offset_m, 0.0, 0.0)


PANDA_QMIN = np.asarray(PANDA.joints.q_min_rad, dtype=float)
PANDA_QMAX = np.asarray(PANDA.joints.q_max_rad, dtype=float)


@pytest.fixture(scope="module")
def kin() -> PandaKinematics:
    return PandaKinematics(ee_offset_m=0.060)


@pytest.fixture(scope="module")
def flange_kin() -> PandaKinematics:
    return PandaKinematics(ee_offset_m=0.0)


def test_urdf_is_found_in_the_example_robot_data_wheel() -> None:
    path = find_panda_urdf()
    assert path.name == "panda.urdf"
    assert path.is_file()


def test_flange_pose_at_ready_pose_matches_franka_dh_parameters(flange_kin) -> None:
    flange_kin.update(READY_Q_RAD)
    position, rotation = flange_kin.ee_pose()
    expected = dh_flange(READY_Q_RAD)
    assert np.allclose(position, expected[:3, 3], atol=1e-6)
    assert np.allclose(rotation, expected[:3, :3], atol=1e-6)
    # the flange is in front of the base, at shoulder-ish height, pointing down
    assert position == pytest.approx([0.3069, 0.0, 0.5903], abs=1e-4)
    assert rotation[:, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-9)


def test_knob_offset_moves_the_ee_60_mm_along_the_flange_z_axis(kin) -> None:
    kin.update(READY_Q_RAD)
    position, _ = kin.ee_pose()
    assert np.allclose(position, dh_flange(READY_Q_RAD, 0.060)[:3, 3], atol=1e-6)
    assert np.linalg.norm(position - kin.flange_position_base_m()) == pytest.approx(0.060)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7))
def test_ee_pose_matches_dh_parameters_anywhere_in_the_joint_range(kin, u) -> None:
    q = 0.5 * (PANDA_QMIN + PANDA_QMAX) + 0.5 * np.asarray(u) * (PANDA_QMAX - PANDA_QMIN)
    kin.update(q)
    position, rotation = kin.ee_pose()
    expected = dh_flange(q, 0.060)
    assert np.allclose(position, expected[:3, 3], atol=1e-6)
    assert np.allclose(rotation, expected[:3, :3], atol=1e-6)


def rotation_log(rotation: np.ndarray) -> np.ndarray:
    """Rotation vector of a (small) rotation matrix."""
    angle = np.arccos(np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0))
    axis = np.array(
        [
            rotation[2, 1] - rotation[1, 2],
            rotation[0, 2] - rotation[2, 0],
            rotation[1, 0] - rotation[0, 1],
        ]
    )
    return axis * (0.5 if angle < 1e-12 else angle / (2.0 * np.sin(angle)))


@pytest.mark.parametrize(
    "q",
    [
        READY_Q_RAD,
        np.array([0.4, 0.3, -0.5, -1.9, 0.7, 1.8, -0.6]),
        np.array([-0.079, 0.696, 0.132, -1.692, -0.161, 2.345, 0.084]),  # thesis Table 3.2 pose 1
    ],
)
def test_jacobian_matches_central_finite_differences_of_the_dh_pose(kin, q) -> None:
    kin.update(q)
    jac = kin.jacobian()
    eps = 1e-6
    numeric = np.zeros((6, 7))
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = eps
        plus, minus = dh_flange(q + dq, 0.060), dh_flange(q - dq, 0.060)
        numeric[:3, j] = (plus[:3, 3] - minus[:3, 3]) / (2 * eps)
        numeric[3:, j] = rotation_log(plus[:3, :3] @ minus[:3, :3].T) / (2 * eps)
    assert np.allclose(jac, numeric, atol=1e-6)


def test_damped_pinv_tracks_a_twist_away_from_singularities(kin) -> None:
    kin.update(READY_Q_RAD)
    twist = np.array([0.1, -0.05, 0.2, 0.3, -0.1, 0.2])
    dq = kin.joint_velocity_for(twist, damping=1e-3)
    assert np.allclose(kin.jacobian() @ dq, twist, atol=1e-5)


def test_nullspace_pull_moves_joints_toward_target_without_moving_the_ee(kin) -> None:
    q = READY_Q_RAD + np.array([0.3, 0.0, -0.3, 0.0, 0.2, 0.0, 0.0])
    kin.update(q)
    dq = kin.joint_velocity_for(
        np.zeros(6), 1e-3, nullspace_target_q=READY_Q_RAD, nullspace_gain=2.0
    )
    assert np.linalg.norm(kin.jacobian() @ dq) < 1e-5
    assert float(dq @ (READY_Q_RAD - q)) > 0.0  # moves toward the target


def test_integrating_pinv_velocities_follows_a_straight_line(kin) -> None:
    q = READY_Q_RAD.copy()
    kin.update(q)
    start, _ = kin.ee_pose()
    twist = np.array([0.1, 0.05, -0.1, 0.0, 0.0, 0.0])
    for _ in range(500):
        kin.update(q)
        q = q + kin.joint_velocity_for(twist, 1e-3, READY_Q_RAD, 1.0) * 1e-3
    kin.update(q)
    end, _ = kin.ee_pose()
    assert np.allclose(end - start, twist[:3] * 0.5, atol=2e-4)


def test_check_accepts_a_moderate_twist_at_ready_pose(kin) -> None:
    check = kin.check_cartesian_velocity(READY_Q_RAD, np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0]))
    assert check.ok
    assert 0.0 < check.velocity_ratio < 1.0
    assert check.manipulability > 0.05
    assert 0.3 < check.reach_m < 0.855


def test_check_flags_a_twist_that_breaks_joint_velocity_limits(kin) -> None:
    check = kin.check_cartesian_velocity(READY_Q_RAD, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0]))
    assert not check.velocity_ok
    assert check.velocity_ratio > 1.0
    assert not check.ok


def test_check_flags_a_joint_that_would_pass_its_position_limit(kin) -> None:
    q = READY_Q_RAD.copy()
    q[6] = PANDA_QMAX[6] - 1e-4  # joint 7 at its upper limit; rotate about the flange axis
    kin.update(q)
    _, rotation = kin.ee_pose()
    twist = np.zeros(6)
    twist[3:] = rotation[:, 2] * 1.0  # ω along the flange z: mostly joint 7
    check = kin.check_cartesian_velocity(q, twist, dt_s=0.001)
    assert not check.position_ok
    assert check.velocity_ok
    assert kin.check_cartesian_velocity(q, -twist).position_ok


def test_check_flags_the_stretched_arm_as_singular_and_out_of_reach(kin) -> None:
    stretched = np.array([0.0, 0.0, 0.0, -0.0698, 0.0, 0.0, 0.0])  # arm straight up
    check = kin.check_cartesian_velocity(stretched, np.zeros(6))
    assert check.near_singularity
    assert check.manipulability < 0.01
    # elbow almost straight, wrist angled so the 88 mm offset extends the arm: 857.9 mm
    reach_q = np.array([0.0, 0.3, 0.0, -0.4774, 0.0, 2.6644, 0.0])
    far = kin.check_cartesian_velocity(reach_q, np.zeros(6))
    assert far.reach_m == pytest.approx(0.8579, abs=2e-4)
    assert not far.reach_ok
    assert not far.ok


def test_joint_limits_of_the_profile_match_the_urdf(kin) -> None:
    model = kin._model  # the one place a test looks inside: the URDF's own limits
    assert np.allclose(model.lowerPositionLimit, PANDA_QMIN)
    assert np.allclose(model.upperPositionLimit, PANDA_QMAX)
    assert np.allclose(model.velocityLimit, np.asarray(PANDA.joints.dq_max_rad_s))


def test_update_rejects_a_configuration_of_the_wrong_shape(kin) -> None:
    with pytest.raises(KinematicsError, match=r"shape \(7,\)"):
        kin.update(np.zeros(9))


def test_ee_offset_outside_half_a_metre_is_rejected() -> None:
    with pytest.raises(KinematicsError, match="ee_offset_m"):
        PandaKinematics(ee_offset_m=0.8)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_ee_position_and_quaternion_are_the_pose_eigen_gives(kin, u) -> None:
    q = PANDA_QMIN + np.asarray(u) * (PANDA_QMAX - PANDA_QMIN)
    kin.update(q)
    position, quaternion = kin.ee_position_and_quaternion()
    expected_position, rotation = kin.ee_pose()
    np.testing.assert_array_equal(position, expected_position)
    np.testing.assert_array_equal(quaternion, pin.Quaternion(rotation).coeffs())  # x, y, z, w
