"""Validation of 3x3 rotation matrices given by users (model builds, configs)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError

ROTATION_TOLERANCE = 1e-6
"""Largest accepted deviation of R^T R from the identity and of det(R) from +1."""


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
