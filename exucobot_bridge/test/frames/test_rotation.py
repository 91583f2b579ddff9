"""frames/rotation.py: quaternion (x, y, z, w) <-> rotation matrix through Pinocchio, checked
against Rodrigues' formula; one quaternion per rotation (w >= 0); bad input named."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.rotation import quaternion_xyzw, rotation_from_quaternion_xyzw


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


@settings(max_examples=80, deadline=None)
@given(axis=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda a: np.linalg.norm(a) > 1e-3), angle=st.floats(-3.14159, 3.14159))
def test_the_quaternion_of_a_rotation_turns_back_into_it(axis, angle) -> None:
    unit = np.asarray(axis) / np.linalg.norm(axis)
    rotation = rodrigues(unit, angle)
    q = quaternion_xyzw(rotation)
    assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
    # x, y, z = sin(θ/2)·axis, w = cos(θ/2), up to the sign that makes w >= 0
    expected = np.array([*np.sin(angle / 2) * unit, np.cos(angle / 2)])
    expected = -expected if expected[3] < 0 else expected
    np.testing.assert_allclose(q, expected, atol=1e-9)
    np.testing.assert_allclose(rotation_from_quaternion_xyzw(q), rotation, atol=1e-12)


@pytest.mark.parametrize(("bad", "why"), [([0.0, 0.0, 0.0, 2.0], "must have unit norm"),
                                         ([np.nan, 0, 0, 1], "must have unit norm"),
                                         ([0.0, 0.0, 1.0], "must be 4 numbers")])
def test_a_quaternion_that_is_not_unit_is_refused_by_name(bad, why) -> None:
    with pytest.raises(ConfigError, match=rf"orientation \(x, y, z, w\) {why}"):
        rotation_from_quaternion_xyzw(bad, "orientation")


@settings(max_examples=80, deadline=None)
@given(axis=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
    lambda a: np.linalg.norm(a) > 1e-3), angle=st.floats(-3.14159, 3.14159),
    noise=st.lists(st.floats(-1e-7, 1e-7), min_size=9, max_size=9))
def test_the_quaternion_is_eigens_of_the_matrix_normalised(axis, angle, noise) -> None:
    # a robot's pose matrix is orthonormal to about 1e-7 only: the same quaternion as Eigen's
    # constructor from the matrix, bit for bit
    rotation = rodrigues(np.asarray(axis) / np.linalg.norm(axis), angle) \
        + np.reshape(noise, (3, 3))
    eigen = pin.Quaternion(rotation)
    eigen.normalize()
    expected = np.array(eigen.coeffs())
    np.testing.assert_array_equal(quaternion_xyzw(rotation),
                                  -expected if expected[3] < 0.0 else expected)
