"""RigidTransform: a rotation and a translation, composed and inverted without 4x4 algebra.

Naming: ``T_a_b`` is the pose of frame b in frame a, so ``p_a = T_a_b.apply(p_b)`` and
``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.rotation import (
    as_rotation_matrix,
    quaternion_xyzw,
    rotation_from_quaternion_xyzw,
)
from exucobot_bridge.read_only import read_only_copy


@dataclass(frozen=True, eq=False)
class RigidTransform:
    """Pose of a child frame in a parent frame: ``p_parent = rotation @ p_child + translation_m``.

    ``rotation`` (3, 3) is validated as a proper rotation; both arrays are read-only copies.
    """

    rotation: NDArray[np.float64]
    translation_m: NDArray[np.float64]

    def __post_init__(self) -> None:
        rotation = as_rotation_matrix(self.rotation, "rotation")
        translation = np.array(self.translation_m, dtype=float).reshape(-1)
        if translation.shape != (3,) or not np.all(np.isfinite(translation)):
            raise ValueError(f"translation_m must be 3 finite numbers, got {translation.tolist()}")
        object.__setattr__(self, "rotation", read_only_copy(rotation, (3, 3)))
        object.__setattr__(self, "translation_m", read_only_copy(translation, (3,)))

    @classmethod
    def identity(cls) -> RigidTransform:
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def from_translation(cls, translation_m: ArrayLike) -> RigidTransform:
        return cls(np.eye(3), np.asarray(translation_m, dtype=float))

    @classmethod
    def from_matrix(cls, matrix: ArrayLike) -> RigidTransform:
        """From a 4x4 homogeneous matrix or a 3x4 [R | t] (OpenVR's HmdMatrix34 layout)."""
        m = np.asarray(matrix, dtype=float)
        if m.shape not in ((4, 4), (3, 4)):
            raise ValueError(f"pose matrix must be 4x4 or 3x4, got shape {m.shape}")
        return cls(m[:3, :3], m[:3, 3])

    @classmethod
    def from_quaternion(
        cls, translation_m: ArrayLike, quaternion_xyzw: ArrayLike
    ) -> RigidTransform:
        """From a position and a unit quaternion (x, y, z, w), as in geometry_msgs/Pose."""
        try:
            rotation = rotation_from_quaternion_xyzw(quaternion_xyzw)
        except ConfigError as exc:
            raise ValueError(str(exc)) from None
        return cls(rotation, np.asarray(translation_m, dtype=float))

    def quaternion_xyzw(self) -> NDArray[np.float64]:
        """The rotation as a unit quaternion (x, y, z, w), w >= 0 (from_quaternion's inverse)."""
        return quaternion_xyzw(self.rotation)

    def _se3(self) -> pin.SE3:
        return pin.SE3(self.rotation, self.translation_m)

    @classmethod
    def _from_se3(cls, placement: pin.SE3) -> RigidTransform:
        return cls(placement.rotation, placement.translation)

    def __matmul__(self, other: RigidTransform) -> RigidTransform:
        """``T_a_b @ T_b_c -> T_a_c`` (pin.SE3 composition)."""
        return RigidTransform._from_se3(self._se3() * other._se3())

    def inverse(self) -> RigidTransform:
        """``T_a_b.inverse() -> T_b_a`` (pin.SE3)."""
        return RigidTransform._from_se3(self._se3().inverse())

    def apply(self, points_child: ArrayLike) -> NDArray[np.float64]:
        """Map points (3,) or (n, 3) from the child to the parent frame."""
        points = np.asarray(points_child, dtype=float)
        return np.asarray(points @ self.rotation.T + self.translation_m, dtype=float)

    def matrix(self) -> NDArray[np.float64]:
        """4x4 homogeneous matrix."""
        return np.array(self._se3().homogeneous, dtype=float)

    def is_close(self, other: RigidTransform, atol: float = 1e-9) -> bool:
        return bool(
            np.allclose(self.rotation, other.rotation, atol=atol)
            and np.allclose(self.translation_m, other.translation_m, atol=atol)
        )
