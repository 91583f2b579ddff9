from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.registration import (
    RegistrationError,
    RegistrationStore,
    register,
)


def _yaw_xr(angle_rad: float) -> np.ndarray:
    """A rotation about the XR space's up axis (+y)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@given(yaw=st.floats(-math.pi, math.pi), pitch=st.floats(-0.9, 0.9),
       ee=st.tuples(*[st.floats(-0.8, 0.8)] * 3),
       touch=st.tuples(*[st.floats(-3.0, 3.0)] * 3))
def test_the_registered_base_puts_the_knobs_centre_one_radius_beyond_the_tip_with_base_z_up(
        yaw: float, pitch: float, ee: tuple[float, float, float],
        touch: tuple[float, float, float]) -> None:
    c, s = math.cos(pitch), math.sin(pitch)
    tilt = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # pitched up or down
    controller = RigidTransform(_yaw_xr(yaw) @ tilt, np.array(touch))
    registration = register(controller, np.array(ee), stamp_ns=1, knob_radius_m=0.035)
    T = registration.T_xr_robotbase
    pointing = -controller.rotation[:, 2]
    level = pointing - np.array([0.0, pointing[1], 0.0])
    toward_robot = level / np.linalg.norm(level)
    assert np.allclose(T.rotation[:, 0], -toward_robot)  # base x: against the pointing
    assert np.allclose(T.rotation[:, 2], [0.0, 1.0, 0.0])  # base z is the XR space's up
    assert np.allclose(T.apply(np.array(ee)), np.array(touch) + 0.035 * toward_robot,
                       atol=1e-9)


def test_a_pinch_puts_the_knobs_centre_at_the_pinch() -> None:
    pinch = np.array([0.2, 1.0, -0.4])
    registration = register(RigidTransform(_yaw_xr(1.0), pinch), np.array([0.4, 0.1, 0.3]),
                            stamp_ns=1, knob_radius_m=0.0)
    assert np.allclose(registration.T_xr_robotbase.apply(np.array([0.4, 0.1, 0.3])), pinch)


def test_a_controller_pointing_along_xr_minus_z_makes_xr_plus_z_the_base_x_axis() -> None:
    registration = register(RigidTransform.identity(), np.array([0.5, 0.0, 0.4]), stamp_ns=1)
    assert np.allclose(registration.T_xr_robotbase.rotation,
                       [[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    # the knob's centre 35 mm beyond the tip along -z: (0, 0, -0.035); the base 0.5 m behind it
    assert np.allclose(registration.T_xr_robotbase.translation_m, [0.0, -0.4, -0.535])


def test_a_knob_farther_than_2_m_from_the_base_is_refused_with_the_reason() -> None:
    with pytest.raises(RegistrationError, match=r"the knob is 2.50 m from the robot base, "
                                                r"farther than 2 m: not the robot's workspace"):
        register(RigidTransform.identity(), np.array([2.5, 0.0, 0.0]), stamp_ns=1)


def test_a_registration_before_any_end_effector_position_is_refused() -> None:
    with pytest.raises(RegistrationError, match=r"no end-effector position yet"):
        register(RigidTransform.identity(), None, stamp_ns=1)


def test_a_controller_pointing_up_gives_no_direction_and_is_refused() -> None:
    pointing_up = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # -z -> +y
    with pytest.raises(RegistrationError, match=r"points 90° out of the horizontal; hold it"):
        register(RigidTransform(pointing_up, np.zeros(3)), np.array([0.5, 0.0, 0.4]), 1)


def test_a_stored_registration_is_loaded_as_it_was_saved(tmp_path: Path) -> None:
    store = RegistrationStore(tmp_path / "sub" / "registration.json")
    assert store.load() is None
    saved = register(RigidTransform(_yaw_xr(0.3), np.array([1.0, 1.1, -0.4])),
                     np.array([0.4, 0.1, 0.3]), stamp_ns=123)
    store.save(saved)
    loaded = store.load()
    assert loaded is not None and loaded.stamp_ns == 123
    assert np.allclose(loaded.T_xr_robotbase.rotation, saved.T_xr_robotbase.rotation)
    assert np.allclose(loaded.T_xr_robotbase.translation_m, saved.T_xr_robotbase.translation_m)


def test_a_file_that_is_not_a_registration_is_refused_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "registration.json"
    path.write_text('{"rotation_xr_robotbase": [1, 2, 3]}')
    with pytest.raises(RegistrationError, match=rf"{path}: not a registration"):
        RegistrationStore(path).load()
