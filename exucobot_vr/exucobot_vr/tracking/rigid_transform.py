"""RigidTransform: a rotation and a translation, composed and inverted without 4x4 algebra.

Naming: ``T_a_b`` is the pose of frame b in frame a, so ``p_a = T_a_b.apply(p_b)`` and
``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.frames.rotation import as_rotation_matrix


def _frozen(values: ArrayLike, shape: tuple[int, ...]) -> NDArray[np.float64]:
    array = np.array(values, dtype=float).reshape(shape)
    array.flags.writeable = False
    return array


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
        object.__setattr__(self, "rotation", _frozen(rotation, (3, 3)))
        object.__setattr__(self, "translation_m", _frozen(translation, (3,)))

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
        q = np.asarray(quaternion_xyzw, dtype=float).reshape(-1)
        norm = float(np.linalg.norm(q))
        if q.shape != (4,) or not np.isfinite(norm) or abs(norm - 1.0) > 1e-3:
            raise ValueError(f"quaternion (x, y, z, w) must have unit norm, got {q.tolist()}")
        x, y, z, w = q / norm
        rotation = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        return cls(rotation, np.asarray(translation_m, dtype=float))

    def quaternion_xyzw(self) -> NDArray[np.float64]:
        """The rotation as a unit quaternion (x, y, z, w), w >= 0 (from_quaternion's inverse)."""
        m = self.rotation
        trace = float(np.trace(m))
        if trace > 0.0:
            s = 2.0 * np.sqrt(trace + 1.0)
            q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4]
        else:
            i = int(np.argmax(np.diag(m)))
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
            q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
            q[i] = s / 4
            q[j] = (m[j, i] + m[i, j]) / s
            q[k] = (m[k, i] + m[i, k]) / s
        quaternion = np.asarray(q, dtype=float)
        quaternion /= np.linalg.norm(quaternion)
        return -quaternion if quaternion[3] < 0.0 else quaternion

    def __matmul__(self, other: RigidTransform) -> RigidTransform:
        """``T_a_b @ T_b_c -> T_a_c``."""
        return RigidTransform(
            self.rotation @ other.rotation, self.rotation @ other.translation_m + self.translation_m
        )

    def inverse(self) -> RigidTransform:
        """``T_a_b.inverse() -> T_b_a``."""
        rotation_t = self.rotation.T
        return RigidTransform(rotation_t, -(rotation_t @ self.translation_m))

    def apply(self, points_child: ArrayLike) -> NDArray[np.float64]:
        """Map points (3,) or (n, 3) from the child to the parent frame."""
        points = np.asarray(points_child, dtype=float)
        return np.asarray(points @ self.rotation.T + self.translation_m, dtype=float)

    def matrix(self) -> NDArray[np.float64]:
        """4x4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.rotation
        m[:3, 3] = self.translation_m
        return m

    def is_close(self, other: RigidTransform, atol: float = 1e-9) -> bool:
        return bool(
            np.allclose(self.rotation, other.rotation, atol=atol)
            and np.allclose(self.translation_m, other.translation_m, atol=atol)
        )
