"""StaticSource: fixed device poses from the configuration (machines without a headset)."""

from __future__ import annotations

from collections.abc import Sequence

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.errors import VrConfigError
from exucobot_vr.tracking.rigid_transform import RigidTransform

FIELDS = 7
"""Numbers per device: position x, y, z (VR frame, m), quaternion x, y, z, w."""


class StaticSource:
    def __init__(self, serials: Sequence[str], poses_vr: Sequence[float]) -> None:
        if len(poses_vr) != FIELDS * len(serials):
            raise VrConfigError(
                f"devices.static_poses has {len(poses_vr)} numbers for {len(serials)} serials; "
                f"it takes {FIELDS} per device (x y z in m, quaternion x y z w)")
        self._poses: dict[str, tuple[RigidTransform, str]] = {}
        for i, serial in enumerate(serials):
            v = [float(x) for x in poses_vr[FIELDS * i:FIELDS * (i + 1)]]
            try:
                pose = RigidTransform.from_quaternion(v[:3], v[3:])
            except ValueError as exc:
                raise VrConfigError(f"devices.static_poses of '{serial}': {exc}") from exc
            self._poses[serial] = (pose, "static")
        self.description = f"static poses of {', '.join(serials) or 'no device'}"

    def poll(self, now_ns: int) -> dict[str, DevicePose]:
        return {serial: DevicePose(serial, kind, pose, now_ns)
                for serial, (pose, kind) in self._poses.items()}

    def close(self) -> None:
        pass
