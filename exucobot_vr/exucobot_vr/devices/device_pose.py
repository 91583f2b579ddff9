"""DevicePose: one tracked VR device's pose in the VR frame."""

from __future__ import annotations

from dataclasses import dataclass

from exucobot_vr.tracking.rigid_transform import RigidTransform


@dataclass(frozen=True)
class DevicePose:
    serial: str
    """Serial number (OpenVR ``Prop_SerialNumber_String``), e.g. 'LHR-1A2B3C4D'."""
    device_class: str
    """'hmd', 'controller', 'tracker', 'base_station' or 'other' as the source reports it --
    informative only: OpenVR reports a tracker switched on before the program as a controller
    (thesis §6.1.4), so devices are chosen by serial, never by class."""
    T_vr_device: RigidTransform
    stamp_ns: int
    """When the pose was read (the caller's clock), ns."""
