from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from exucobot_vr.tracking import RigidTransform

angles = st.floats(-np.pi, np.pi, allow_nan=False)
coords = st.floats(-5.0, 5.0, allow_nan=False)


def _rot(a: float, b: float, c: float) -> np.ndarray:
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return rz @ ry @ rx


@settings(max_examples=60, deadline=None)
@given(angles, angles, angles, coords, coords, coords, coords, coords, coords)
def test_inverse_composes_to_identity_and_maps_points_back(a, b, c, x, y, z, px, py, pz) -> None:
    T = RigidTransform(_rot(a, b, c), [x, y, z])
    assert (T @ T.inverse()).is_close(RigidTransform.identity(), atol=1e-9)
    p = np.array([px, py, pz])
    assert np.allclose(T.inverse().apply(T.apply(p)), p, atol=1e-9)
    assert np.allclose(T.apply(p), (T.matrix() @ np.append(p, 1.0))[:3], atol=1e-12)


def test_composition_applies_the_right_transform_first() -> None:
    T_a_b = RigidTransform(_rot(np.pi / 2, 0, 0), [1.0, 0.0, 0.0])
    T_b_c = RigidTransform.from_translation([0.0, 2.0, 0.0])
    assert np.allclose((T_a_b @ T_b_c).apply([0.0, 0.0, 0.0]), [1.0 - 2.0, 0.0, 0.0])


def test_quaternion_of_a_quarter_turn_about_z() -> None:
    s = np.sqrt(0.5)
    T = RigidTransform.from_quaternion([0.0, 0.0, 0.0], [0.0, 0.0, s, s])
    assert np.allclose(T.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0])


def test_from_openvr_3x4_matrix_reads_rotation_and_translation() -> None:
    m = np.hstack([_rot(0.3, 0.2, 0.1), [[1.0], [2.0], [3.0]]])
    T = RigidTransform.from_matrix(m)
    assert np.allclose(T.translation_m, [1.0, 2.0, 3.0]) and np.allclose(T.rotation, m[:, :3])


def test_non_unit_quaternion_and_reflection_are_refused() -> None:
    with pytest.raises(ValueError, match="unit norm"):
        RigidTransform.from_quaternion([0, 0, 0], [0, 0, 0, 2])
    with pytest.raises(ValueError, match="reflection"):
        RigidTransform(np.diag([1.0, 1.0, -1.0]), [0, 0, 0])


@given(st.tuples(*[st.floats(-1.0, 1.0)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1))
def test_quaternion_xyzw_gives_back_the_rotation_it_was_built_from(q: tuple[float, ...]) -> None:
    quaternion = np.asarray(q) / np.linalg.norm(q)
    T = RigidTransform.from_quaternion(np.zeros(3), quaternion)
    back = RigidTransform.from_quaternion(np.zeros(3), T.quaternion_xyzw())
    assert np.allclose(back.rotation, T.rotation, atol=1e-9)
    assert T.quaternion_xyzw()[3] >= 0.0
