"""The tracking chain with known poses, against the original RobotVrInterface arithmetic."""

from __future__ import annotations

import numpy as np
import pytest

from exucobot_bridge.kinematics.panda_kinematics import READY_Q_RAD, PandaKinematics
from exucobot_vr.errors import VrConfigError
from exucobot_vr.tracking import RigidTransform, TrackingChain, TrackingConfig

HHC = np.array([1.38436, 0.833307, 0.326828])
HHC_TO_RB = np.array([0.86, -0.045, -0.43])
CORR = np.array([0.0, -0.25, 0.0])
REMAP = np.array([[-1, 0, 0], [0, 0, 1], [0, 1, 0]], dtype=float)


def _rot_z(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def _rot_x(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def test_robot_base_sits_at_hhc_plus_correction_plus_offset_in_vr() -> None:
    chain = TrackingChain(TrackingConfig())
    assert np.allclose(chain.T_vr_robotbase.translation_m, [2.24436, 0.538307, -0.103172])


def test_axis_remap_of_the_end_effector_position() -> None:
    """x_base -> -x_vr, y_base -> +z_vr, z_base -> +y_vr (the original's R @ eefPos)."""
    chain = TrackingChain(TrackingConfig())
    base = chain.T_vr_robotbase.translation_m
    for axis_base, axis_vr in (([1, 0, 0], [-1, 0, 0]), ([0, 1, 0], [0, 0, 1]),
                               ([0, 0, 1], [0, 1, 0])):
        assert np.allclose(chain.ee_position_vr_m(np.array(axis_base) * 0.3) - base,
                           np.array(axis_vr) * 0.3)
    # the thesis start pose [0.4, 0, 0.1] m (§7.3)
    assert np.allclose(chain.ee_position_vr_m([0.4, 0.0, 0.1]), base + np.array([-0.4, 0.1, 0.0]))


def test_remap_is_the_thesis_model_rotation_and_its_own_inverse() -> None:
    view = _rot_z(np.pi) @ _rot_x(np.pi / 2)  # example4_1.py: setRotationMatrix(viewMatrix)
    assert np.allclose(view, REMAP, atol=1e-12)
    assert np.allclose(REMAP @ REMAP, np.eye(3))


def test_mbs_origin_matches_the_original_determine_robot_start_position() -> None:
    """origin_scene = rotM @ (HHC + CORR + HHC_TO_RB + R @ eef - ipOffset) in the original, with
    the pendulum's UIP 0.5 m below the pivot (ipOffset [0, -l, 0] in VR axes)."""
    eef_base = np.array([0.4, 0.02, 0.1])
    length = 0.5
    origin_scene = REMAP @ (HHC + CORR + HHC_TO_RB + REMAP @ eef_base - np.array([0, -length, 0]))
    chain = TrackingChain(TrackingConfig(), rotation_base_mbs=np.eye(3))
    T_vr_mbs = chain.mbs_placement(eef_base, [0.0, 0.0, -length])
    # the original's scene frame is rotM @ vr (rotM its own inverse)
    assert np.allclose(REMAP @ T_vr_mbs.translation_m, origin_scene, atol=1e-12)
    # and the UIP lands on the EE
    assert np.allclose(T_vr_mbs.apply([0.0, 0.0, -length]), chain.ee_position_vr_m(eef_base))


def test_model_rotation_turns_the_uip_offset() -> None:
    """A model built with MBS x = robot y (R_base_mbs = RotZ(90°)): a UIP at MBS +x sits at the
    EE, so the MBS origin is 0.2 m along -y_base, i.e. along -z_vr, of the EE."""
    chain = TrackingChain(TrackingConfig(), rotation_base_mbs=_rot_z(np.pi / 2))
    ee = np.array([0.4, 0.0, 0.3])
    T_vr_mbs = chain.mbs_placement(ee, [0.2, 0.0, 0.0])
    expected = chain.ee_position_vr_m(ee) + np.array([0.0, 0.0, -0.2])
    assert np.allclose(T_vr_mbs.translation_m, expected)


def test_live_hhc_reading_moves_the_robot_base() -> None:
    chain = TrackingChain(TrackingConfig())
    chain.use_hhc_position(HHC + np.array([0.1, 0.0, 0.0]))
    assert np.allclose(chain.T_vr_robotbase.translation_m, [2.34436, 0.538307, -0.103172])


def test_hand_model_offset_is_in_the_tracker_frame_and_the_correction_in_vr() -> None:
    chain = TrackingChain(TrackingConfig())
    p = np.array([1.0, 1.2, 0.5])
    hand = chain.hand_pose_vr(RigidTransform.from_translation(p))
    assert np.allclose(hand.translation_m, p + CORR + [0.02, 0.06, 0.0])
    turned = chain.hand_pose_vr(RigidTransform(_rot_z(np.pi / 2), p))  # tracker yawed 90°
    assert np.allclose(turned.translation_m, p + CORR + [-0.06, 0.02, 0.0])
    assert np.allclose(turned.rotation, _rot_z(np.pi / 2))


def test_forward_kinematics_feeds_the_chain_like_the_pose_topic() -> None:
    """Pinocchio FK of the ready pose gives the knob position the bridge publishes; in VR it is
    the robot base plus the remapped FK position."""
    kin = PandaKinematics(ee_offset_m=0.06)
    kin.update(READY_Q_RAD)
    ee_base = kin.ee_pose()[0]
    assert 0.25 < ee_base[0] < 0.45 and abs(ee_base[1]) < 1e-6 and 0.3 < ee_base[2] < 0.7
    chain = TrackingChain(TrackingConfig())
    assert np.allclose(chain.ee_position_vr_m(ee_base),
                       chain.T_vr_robotbase.translation_m + REMAP @ ee_base)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("rotation_vr_robotbase", (1.0, 0, 0, 0, 1, 0, 0, 0, -1), "reflection"),
    ("rotation_room_vr", (1.0, 0, 0), "9 numbers"),
    ("hhc_position_vr_m", (1.0, float("nan"), 0.0), "hhc_position_vr_m"),
    ("vr_fps", 0.0, "vr_fps"),
])
def test_invalid_tracking_config_names_the_field(field: str, value: object, match: str) -> None:
    with pytest.raises(VrConfigError, match=match):
        TrackingConfig(**{field: value})  # type: ignore[arg-type]
