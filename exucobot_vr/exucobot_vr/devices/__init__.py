"""Tracking-device input behind one interface (OpenVR, static, replay), chosen by serial."""

from exucobot_vr.devices.device_pose import DevicePose
from exucobot_vr.devices.device_source import DeviceSelection, DeviceSource
from exucobot_vr.devices.source_factory import DeviceConfig, open_source

__all__ = ["DeviceConfig", "DevicePose", "DeviceSelection", "DeviceSource", "open_source"]
