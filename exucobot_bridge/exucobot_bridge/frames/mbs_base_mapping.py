"""Mapping between the multibody (MBS) frame and the robot base frame (thesis §3.3.1).

The user interaction point (UIP) moves in the MBS frame; the robot end-effector moves in the robot
base frame. At start the UIP is placed on the end-effector's start position:

    p_base = R_base_from_mbs @ p_mbs + offset_base,
    offset_base = p_start_base - R_base_from_mbs @ p_uip_start_mbs.

Velocities and accelerations are free vectors: they are rotated, never offset. A force measured
in the base frame is mapped back with R^T (the inverse rotation), also without offset.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.rotation import as_rotation_matrix

Vector3 = NDArray[np.float64]


class BaseMotion(NamedTuple):
    """UIP motion expressed in the robot base frame."""

    position_base_m: Vector3
    """Position, shape (3,), m."""
    velocity_base_m_s: Vector3
    """Velocity, shape (3,), m/s."""
    acceleration_base_m_s2: Vector3
    """Acceleration, shape (3,), m/s²."""


def _vector3(value: ArrayLike, name: str) -> Vector3:
    vector = np.array(value, dtype=float)
    if vector.shape != (3,):
        raise ConfigError(f"{name} must have 3 components, got shape {vector.shape}")
    if not np.all(np.isfinite(vector)):
        raise ConfigError(f"{name} has a non-finite component: {vector.tolist()}")
    return vector


@dataclass(frozen=True)
class MbsBaseMapping:
    """Rigid mapping MBS frame -> robot base frame: a rotation and an offset.

    Stored as tuples so the value is immutable and hashable; the methods return numpy arrays.
    Build it with :meth:`from_start_pose` once the robot's start pose is known.
    """

    rotation_base_from_mbs: tuple[tuple[float, float, float], ...]
    """R with v_base = R @ v_mbs, 3x3, a proper rotation."""
    offset_base_m: tuple[float, float, float]
    """Position of the MBS origin in the base frame, m."""

    def __post_init__(self) -> None:
        rotation = as_rotation_matrix(self.rotation_base_from_mbs, "rotation_base_from_mbs")
        offset = _vector3(self.offset_base_m, "offset_base_m")
        object.__setattr__(self, "rotation_base_from_mbs", tuple(map(tuple, rotation.tolist())))
        object.__setattr__(self, "offset_base_m", tuple(offset.tolist()))

    @classmethod
    def from_start_pose(
        cls,
        start_position_base_m: ArrayLike,
        uip_position_mbs_m: ArrayLike,
        rotation_base_from_mbs: ArrayLike | None = None,
    ) -> MbsBaseMapping:
        """Mapping that puts the UIP's current MBS position onto the robot's start position.

        Args:
            start_position_base_m: end-effector start position in the base frame, shape (3,), m.
            uip_position_mbs_m: UIP position in the MBS frame at the same instant, shape (3,), m.
            rotation_base_from_mbs: 3x3 rotation MBS -> base; ``None`` means identity (the thesis
                recommends building the MBS with the robot base's orientation).
        """
        rotation = as_rotation_matrix(
            np.eye(3) if rotation_base_from_mbs is None else rotation_base_from_mbs,
            "rotation_base_from_mbs",
        )
        start = _vector3(start_position_base_m, "start_position_base_m")
        uip = _vector3(uip_position_mbs_m, "uip_position_mbs_m")
        offset = start - rotation @ uip
        return cls(tuple(map(tuple, rotation.tolist())), tuple(offset.tolist()))

    @property
    def rotation(self) -> NDArray[np.float64]:
        """R_base_from_mbs as a fresh 3x3 array."""
        return np.array(self.rotation_base_from_mbs)

    def position_to_base(self, position_mbs_m: ArrayLike) -> Vector3:
        """Point in the MBS frame (m) -> point in the base frame (m): rotated and offset."""
        result: Vector3 = self.rotation @ np.asarray(position_mbs_m, dtype=float) + np.array(
            self.offset_base_m
        )
        return result

    def position_to_mbs(self, position_base_m: ArrayLike) -> Vector3:
        """Inverse of :meth:`position_to_base`."""
        result: Vector3 = self.rotation.T @ (
            np.asarray(position_base_m, dtype=float) - np.array(self.offset_base_m)
        )
        return result

    def vector_to_base(self, vector_mbs: ArrayLike) -> Vector3:
        """Free vector (velocity, acceleration, force) MBS -> base: rotated only, same unit."""
        result: Vector3 = self.rotation @ np.asarray(vector_mbs, dtype=float)
        return result

    def vector_to_mbs(self, vector_base: ArrayLike) -> Vector3:
        """Free vector base -> MBS (e.g. the filtered user force, N): rotated by R^T only."""
        result: Vector3 = self.rotation.T @ np.asarray(vector_base, dtype=float)
        return result

    def motion_to_base(
        self,
        position_mbs_m: ArrayLike,
        velocity_mbs_m_s: ArrayLike,
        acceleration_mbs_m_s2: ArrayLike,
    ) -> BaseMotion:
        """UIP position, velocity and acceleration MBS -> base (offset applied to position only)."""
        return BaseMotion(
            self.position_to_base(position_mbs_m),
            self.vector_to_base(velocity_mbs_m_s),
            self.vector_to_base(acceleration_mbs_m_s2),
        )
