"""TrackingConfig: the constants that place the robot and the hand in the VR frame.

Defaults are the thesis lab's values (``RobotVrInterface.py``, thesis §6.1.3), so the chain and
its tests reproduce the original; ``config/thesis_lab.yaml`` lists them as an example to copy.

Frames:
    vr          OpenVR tracking base (SteamVR standing universe: y up), m.
    hhc         the hand-held controller (HHC) in its mounting station at the robot table.
    robotbase   the robot base (``panda_link0``), z up.
    room        the frame the room (floor, walls, tables) and the desktop view are given in:
                ``p_room = rotation_room_vr @ (p_vr - vr_position_correction_m)`` -- the
                thesis's model rotation (``setRotationMatrix(RotZ(pi) @ RotX(pi/2))``), z up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.rotation import as_rotation_matrix
from exucobot_vr.errors import VrConfigError

Vector3 = tuple[float, float, float]
Matrix3Flat = tuple[float, float, float, float, float, float, float, float, float]

THESIS_REMAP_VR_ROBOTBASE: Matrix3Flat = (-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0)
"""The axis remap the original applied to the end-effector position (``R @ eefPos`` in
``determineRobotStartPosition``): x_vr = -x_base, y_vr = z_base, z_vr = y_base (row-major).
It equals the thesis model rotation RotZ(pi) @ RotX(pi/2), which is its own inverse."""


@dataclass(frozen=True)
class TrackingConfig:
    """Tracking constants (thesis §6.1.3); vectors in m, rotations as 9 row-major numbers."""

    hhc_position_vr_m: Vector3 = (1.38436, 0.833307, 0.326828)
    """``HHC_POS_IN_VR_FRAME``: the HHC in its mounting station, VR frame (measured once)."""
    hhc_to_robot_base_vr_m: Vector3 = (0.86, -0.045, -0.43)
    """``HHC_TO_ROBOT_BASE``: HHC -> robot base origin, expressed in VR axes (by hand)."""
    vr_position_correction_m: Vector3 = (0.0, -0.25, 0.0)
    """``VR_POS_CORRECTION``: empirical shift of everything shown, VR frame."""
    hand_model_offset_m: Vector3 = (0.02, 0.06, 0.0)
    """``HAND_MODEL_OFFSET``: hand tracker origin -> hand model origin, tracker frame."""
    rotation_vr_robotbase: Matrix3Flat = THESIS_REMAP_VR_ROBOTBASE
    """R_vr_robotbase (row-major): robot base axes in VR axes."""
    rotation_room_vr: Matrix3Flat = THESIS_REMAP_VR_ROBOTBASE
    """R_room_vr (row-major): the model rotation of the thesis (room and view frame)."""
    vr_fps: float = 60.0
    """``VR_FPS``: render rate, Hz."""

    def __post_init__(self) -> None:
        for name in ("hhc_position_vr_m", "hhc_to_robot_base_vr_m", "vr_position_correction_m",
                     "hand_model_offset_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise VrConfigError(f"{name} must be 3 finite numbers [x, y, z] in m, "
                                    f"got {list(getattr(self, name))}")
        for name in ("rotation_vr_robotbase", "rotation_room_vr"):
            values = tuple(getattr(self, name))
            if len(values) != 9:
                raise VrConfigError(f"{name} must be 9 numbers (3x3 row-major), got {len(values)}")
            try:
                as_rotation_matrix(np.reshape(values, (3, 3)), name)
            except ConfigError as exc:
                raise VrConfigError(str(exc)) from exc
        if not np.isfinite(self.vr_fps) or not 1.0 <= self.vr_fps <= 240.0:
            raise VrConfigError(f"vr_fps={self.vr_fps!r} must be within [1, 240] Hz")

    def matrix(self, name: str) -> NDArray[np.float64]:
        """One of the rotation fields as a 3x3 array."""
        return np.reshape(np.asarray(getattr(self, name), dtype=float), (3, 3))

    def vector(self, name: str) -> NDArray[np.float64]:
        """One of the vector fields as a (3,) array, m."""
        return np.asarray(getattr(self, name), dtype=float)
