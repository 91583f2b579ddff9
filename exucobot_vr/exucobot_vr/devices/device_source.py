"""The device-input interface and the choice of devices by serial number.

Every source (OpenVR, static, replay) implements :class:`DeviceSource`: ``poll(now_ns)``
returns the valid poses it knows, keyed by serial. :class:`DeviceSelection` picks the
hand-held controller (HHC) in the mounting station and the hand tracker by their configured
serials -- never "the first tracker found" (thesis §6.1.4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.errors import DeviceNotFoundError


class DeviceSource(Protocol):
    description: str
    """One line for logs: which source and what it reads."""

    def poll(self, now_ns: int) -> dict[str, DevicePose]:
        """Valid poses at ``now_ns`` by serial (devices without a valid pose are left out)."""
        ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class DeviceSelection:
    hhc_serial: str = ""
    """Serial of the HHC in its mounting station; '' uses the configured HHC position."""
    hand_tracker_serial: str = ""
    """Serial of the tracker on the user's hand; '' draws no hand."""

    def pick(self, poses: dict[str, DevicePose]) -> tuple[DevicePose | None, DevicePose | None]:
        """(HHC, hand tracker) from ``poses``; a configured serial that is absent gives None."""
        return (poses.get(self.hhc_serial) if self.hhc_serial else None,
                poses.get(self.hand_tracker_serial) if self.hand_tracker_serial else None)

    def require(self, poses: dict[str, DevicePose]) -> None:
        """Raise DeviceNotFoundError naming each configured serial missing from ``poses`` and
        listing the devices that are present."""
        missing = [f"{role} '{serial}'" for role, serial in
                   (("HHC", self.hhc_serial), ("hand tracker", self.hand_tracker_serial))
                   if serial and serial not in poses]
        if missing:
            seen = ", ".join(f"{p.serial} ({p.device_class})" for p in poses.values()) or "none"
            raise DeviceNotFoundError(f"{' and '.join(missing)} not found; devices seen: {seen}")
