"""TrackingChain: VR base -> HHC -> robot base -> end effector -> MBS origin; tracker -> hand.

The thesis chain (§4.3.2, ``determineRobotStartPosition``)::

    p_vr(robot base) = HHC_POS_IN_VR_FRAME + VR_POS_CORRECTION + HHC_TO_ROBOT_BASE
    p_vr(EE)         = p_vr(robot base) + R_vr_robotbase @ p_base(EE)      (the axis remap)
    p_vr(MBS origin) = p_vr(EE) - R_vr_mbs @ p_mbs(UIP)

with ``R_vr_mbs = R_vr_robotbase @ R_base_mbs`` (the model's MBS -> robot base rotation). The
thesis subtracted the UIP offset given by the model author; here it is read from the mirrored
state, and the placement is locked once from the first (EE pose, state) pair, as the original
did at start, so the mirrored model stays put while the robot follows it.

The hand (§4.3.1): ``T_vr_hand = Tc @ T_vr_tracker @ Translation(HAND_MODEL_OFFSET)`` where
``Tc`` shifts by ``VR_POS_CORRECTION`` (the original added it to the tracker position).
Nothing here reads a clock or a device.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.tracking.tracking_config import TrackingConfig


class TrackingChain:
    """The fixed part of the chain from a :class:`TrackingConfig` and the model's rotation.

    Args:
        config: tracking constants.
        rotation_base_mbs: R_base_mbs (3, 3) of the model (``ModelBuild.rotation_matrix()``).
    """

    def __init__(self, config: TrackingConfig, rotation_base_mbs: ArrayLike | None = None) -> None:
        self.config = config
        correction_vr_m = config.vector("vr_position_correction_m")
        self._correction = RigidTransform.from_translation(correction_vr_m)
        rotation_base_mbs = np.eye(3) if rotation_base_mbs is None else rotation_base_mbs
        self._rotation_base_mbs = np.asarray(rotation_base_mbs, dtype=float)
        self.T_vr_robotbase = self.robot_base_in_vr(config.vector("hhc_position_vr_m"))
        self.T_vr_room = RigidTransform(config.matrix("rotation_room_vr").T,
                                        config.vector("vr_position_correction_m"))
        self._hand_offset = RigidTransform.from_translation(config.vector("hand_model_offset_m"))

    def robot_base_in_vr(self, hhc_position_vr_m: ArrayLike) -> RigidTransform:
        """T_vr_robotbase from an HHC position (the configured constant or a live reading)."""
        c = self.config
        origin = (np.asarray(hhc_position_vr_m, dtype=float) + c.vector("vr_position_correction_m")
                  + c.vector("hhc_to_robot_base_vr_m"))
        return RigidTransform(c.matrix("rotation_vr_robotbase"), origin)

    def use_hhc_position(self, hhc_position_vr_m: ArrayLike) -> None:
        """Re-anchor the robot base at a live HHC position (VR frame, m)."""
        self.T_vr_robotbase = self.robot_base_in_vr(hhc_position_vr_m)

    def ee_position_vr_m(self, ee_position_base_m: ArrayLike) -> NDArray[np.float64]:
        """End-effector position in the VR frame from its position in the robot base frame."""
        return self.T_vr_robotbase.apply(ee_position_base_m)

    def ee_pose_vr(self, T_base_ee: RigidTransform) -> RigidTransform:
        return self.T_vr_robotbase @ T_base_ee

    def mbs_placement(self, ee_position_base_m: ArrayLike,
                      uip_position_mbs_m: ArrayLike) -> RigidTransform:
        """T_vr_mbs such that the UIP (MBS frame) sits at the end effector (robot base frame)."""
        T_base_mbs = RigidTransform(
            self._rotation_base_mbs,
            np.asarray(ee_position_base_m, dtype=float)
            - self._rotation_base_mbs @ np.asarray(uip_position_mbs_m, dtype=float),
        )
        return self.T_vr_robotbase @ T_base_mbs

    def hand_pose_vr(self, T_vr_tracker: RigidTransform) -> RigidTransform:
        """Pose of the hand model in the VR frame from the hand tracker's pose."""
        return self._correction @ T_vr_tracker @ self._hand_offset
