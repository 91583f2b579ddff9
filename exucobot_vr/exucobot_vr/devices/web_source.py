"""WebDeviceSource: the devices the headset view's pages track (WebXR), registered to the robot.

vr_sync's web viewer turns each page's device poses (headset, controllers' tips, hands' palms,
in the headset's space) into the VR frame through the registration and hands them here; their
serials are the device names (``controller_right``, ``hand_left``, ...), so
``devices.hand_tracker_serial: hand_right`` draws the user's tracked right hand. A device the
page stopped reporting for ``max_age_s`` is left out (no longer tracked).
"""

from __future__ import annotations

from collections.abc import Mapping

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.tracking.rigid_transform import RigidTransform

MAX_AGE_S = 0.5


class WebDeviceSource:
    def __init__(self, max_age_s: float = MAX_AGE_S) -> None:
        self._max_age_ns = int(max_age_s * 1e9)
        self._poses: dict[str, DevicePose] = {}
        self.description = "the headset view's registered devices (web viewer)"

    def update(self, poses_vr: Mapping[str, RigidTransform], now_ns: int) -> None:
        """The newest registered poses (VR frame) by device name, received at ``now_ns``."""
        for name, T_vr_device in poses_vr.items():
            kind = "hmd" if name == "headset" else name.split("_", 1)[0]
            self._poses[name] = DevicePose(name, kind, T_vr_device, now_ns)

    def poll(self, now_ns: int) -> dict[str, DevicePose]:
        return {name: pose for name, pose in self._poses.items()
                if now_ns - pose.stamp_ns <= self._max_age_ns}

    def close(self) -> None:
        self._poses.clear()
