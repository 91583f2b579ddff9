"""3x3 rotation matrices: validation of those users give (model builds, configs), and the
quaternion (x, y, z, w) conversions through Pinocchio."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError

ROTATION_TOLERANCE = 1e-6
"""Largest accepted deviation of R^T R from the identity and of det(R) from +1."""

_ORIGIN = np.zeros(3)


def as_rotation_matrix(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a float 3x3 proper rotation matrix (orthonormal, det = +1).

    Raises:
        ConfigError: naming ``name`` if the shape is not 3x3, an entry is not finite, the matrix is
            not orthonormal, or it is a reflection (det = -1).
    """
    try:
        rotation = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name} must be a 3x3 rotation matrix of numbers: {exc}") from exc
    if rotation.shape != (3, 3):
        raise ConfigError(f"{name} must be a 3x3 rotation matrix, got shape {rotation.shape}")
    if not np.all(np.isfinite(rotation)):
        raise ConfigError(f"{name} has a non-finite entry: {rotation.tolist()}")
    orthonormality_error = float(np.max(np.abs(rotation.T @ rotation - np.eye(3))))
    if orthonormality_error > ROTATION_TOLERANCE:
        raise ConfigError(
            f"{name} is not orthonormal (max |R^T R - I| = {orthonormality_error:.3g}, "
            f"tolerance {ROTATION_TOLERANCE:g})"
        )
    if np.linalg.det(rotation) < 0.0:
        raise ConfigError(f"{name} is a reflection (det = -1), not a rotation")
    return rotation


def quaternion_xyzw(rotation: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (4,) x, y, z, w with w >= 0 of a 3x3 rotation matrix (Pinocchio's
    `pin.Quaternion`; the sign is chosen so that one rotation has one quaternion)."""
    # Eigen's quaternion of the matrix through `pin.SE3ToXYZQUAT`, not `pin.Quaternion(R)`:
    # eigenpy's rotation-matrix constructor leaks 80 B a call (libfranka_state, every tick)
    placement = pin.SE3(np.asarray(rotation, dtype=float), _ORIGIN)
    q = pin.Quaternion(pin.SE3ToXYZQUAT(placement)[3:])  # from coefficients x, y, z, w
    q.normalize()
    coeffs = np.array(q.coeffs(), dtype=float)  # x, y, z, w
    return -coeffs if coeffs[3] < 0.0 else coeffs


def rotation_from_quaternion_xyzw(quaternion_xyzw: ArrayLike, name: str = "quaternion"
                                  ) -> NDArray[np.float64]:
    """The 3x3 rotation matrix of a unit quaternion (x, y, z, w), as in geometry_msgs/Pose
    (Pinocchio's `pin.Quaternion`).

    Raises:
        ConfigError: naming ``name`` if it is not 4 numbers, or not finite of unit norm (±1e-3).
    """
    q = np.asarray(quaternion_xyzw, dtype=float).reshape(-1)
    if q.shape != (4,):
        raise ConfigError(f"{name} (x, y, z, w) must be 4 numbers, got {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise ConfigError(f"{name} (x, y, z, w) must have unit norm, got {q.tolist()}")
    unit = pin.Quaternion(q / norm)  # from coefficients x, y, z, w
    return np.array(unit.toRotationMatrix(), dtype=float)
