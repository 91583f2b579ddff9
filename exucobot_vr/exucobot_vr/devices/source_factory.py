"""Open the configured device source; 'auto' falls back from OpenVR to the static source."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from exucobot_vr.devices.device_source import DeviceSource
from exucobot_vr.devices.openvr_source import OpenVRSource
from exucobot_vr.devices.replay_source import ReplaySource
from exucobot_vr.devices.static_source import StaticSource
from exucobot_vr.devices.web_source import WebDeviceSource
from exucobot_vr.errors import DeviceUnavailableError, VrConfigError

SOURCES = ("auto", "openvr", "static", "replay", "web")


@dataclass(frozen=True)
class DeviceConfig:
    source: str = "auto"
    """'openvr', 'static', 'replay', 'web' (the headset view's registered devices, needs
    web.enable), or 'auto' (OpenVR when a runtime runs, else static)."""
    hhc_serial: str = ""
    hand_tracker_serial: str = ""
    static_serials: tuple[str, ...] = ()
    static_poses: tuple[float, ...] = ()
    """7 numbers per static serial: x y z (VR frame, m), quaternion x y z w."""
    replay_file: str = ""

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise VrConfigError(f"unknown devices.source '{self.source}'; choose one of: "
                                f"{', '.join(SOURCES)}")
        if self.source == "replay" and not self.replay_file:
            raise VrConfigError("devices.source:=replay needs devices.replay_file (an MCAP)")


def open_source(config: DeviceConfig, warn: Callable[[str], None]) -> DeviceSource:
    """The configured source. 'auto' tries OpenVR and, when it is unavailable, warns with the
    reason and uses the static poses. Raises DeviceUnavailableError for an explicit source
    that cannot be opened."""
    if config.source in ("openvr", "auto"):
        try:
            return OpenVRSource()
        except DeviceUnavailableError as exc:
            if config.source == "openvr":
                raise
            warn(f"{exc}; falling back to the static device poses")
    if config.source == "replay":
        return ReplaySource(config.replay_file)
    if config.source == "web":
        return WebDeviceSource()
    return StaticSource(config.static_serials, config.static_poses)
