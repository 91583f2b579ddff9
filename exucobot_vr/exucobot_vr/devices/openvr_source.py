"""OpenVRSource: device poses from SteamVR through the ``openvr`` PyPI binding.

Opened as a background application (it needs a running SteamVR, not the HMD's display). When
no runtime is installed or SteamVR is not running, construction raises
:class:`~exucobot_vr.errors.DeviceUnavailableError` saying so and naming the fallbacks.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.errors import DeviceUnavailableError
from exucobot_vr.tracking.rigid_transform import RigidTransform

FALLBACK_HINT = ("use devices.source:=static (poses from the config) or devices.source:=replay "
                 "(devices.replay_file, an MCAP of PoseStamped)")


class OpenVRSource:
    def __init__(self) -> None:
        try:
            import openvr
        except ImportError as exc:
            raise DeviceUnavailableError(f"the openvr binding is not installed; {FALLBACK_HINT}"
                                         ) from exc
        self._openvr: Any = openvr
        if not openvr.isRuntimeInstalled():
            raise DeviceUnavailableError(
                f"no OpenVR runtime (SteamVR) is installed on this machine; {FALLBACK_HINT}")
        try:
            self._system: Any = openvr.init(openvr.VRApplication_Background)
        except openvr.OpenVRError as exc:
            raise DeviceUnavailableError(
                f"OpenVR did not start ({type(exc).__name__}: {exc}); is SteamVR running with "
                f"the headset connected? Else {FALLBACK_HINT}") from exc
        self._classes = {
            openvr.TrackedDeviceClass_HMD: "hmd",
            openvr.TrackedDeviceClass_Controller: "controller",
            openvr.TrackedDeviceClass_GenericTracker: "tracker",
            openvr.TrackedDeviceClass_TrackingReference: "base_station",
        }
        self.description = "OpenVR (SteamVR), standing universe"

    def poll(self, now_ns: int) -> dict[str, DevicePose]:
        vr = self._openvr
        poses = self._system.getDeviceToAbsoluteTrackingPose(
            vr.TrackingUniverseStanding, 0.0, vr.k_unMaxTrackedDeviceCount)
        out = {}
        for index in range(vr.k_unMaxTrackedDeviceCount):
            pose = poses[index]
            if not pose.bDeviceIsConnected or not pose.bPoseIsValid:
                continue
            serial = self._system.getStringTrackedDeviceProperty(index, vr.Prop_SerialNumber_String)
            m = pose.mDeviceToAbsoluteTracking
            matrix = np.array([[m[r][c] for c in range(4)] for r in range(3)])
            kind = self._classes.get(self._system.getTrackedDeviceClass(index), "other")
            out[serial] = DevicePose(serial, kind, RigidTransform.from_matrix(matrix), now_ns)
        return out

    def close(self) -> None:
        self._openvr.shutdown()
