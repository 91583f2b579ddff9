"""Device input: selection by serial, static and MCAP replay sources, OpenVR's clear refusal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import openvr
import pytest
from mcap_ros2.writer import Writer

from exucobot_vr.devices import DeviceConfig, DevicePose, DeviceSelection, open_source
from exucobot_vr.devices.openvr_source import OpenVRSource
from exucobot_vr.devices.replay_source import ReplaySource
from exucobot_vr.devices.static_source import StaticSource
from exucobot_vr.errors import DeviceNotFoundError, DeviceUnavailableError, VrConfigError
from exucobot_vr.tracking import RigidTransform

POSE_STAMPED = """std_msgs/Header header
geometry_msgs/Pose pose
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Pose
Point position
Quaternion orientation
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
"""
MS = 1_000_000


def _pose(serial: str, kind: str, x: float) -> DevicePose:
    return DevicePose(serial, kind, RigidTransform.from_translation([x, 0.0, 0.0]), 0)


def test_devices_are_picked_by_serial_not_by_class_or_order() -> None:
    """§6.1.4: a tracker switched on before the program is reported as a controller, and another
    controller may come first; the configured serials still pick the right devices."""
    poses = {"LHR-OTHER": _pose("LHR-OTHER", "controller", 1.0),
             "LHR-HAND": _pose("LHR-HAND", "controller", 2.0),   # the tracker, misreported
             "LHR-HHC": _pose("LHR-HHC", "controller", 3.0)}
    hhc, hand = DeviceSelection("LHR-HHC", "LHR-HAND").pick(poses)
    assert hhc is not None and hhc.serial == "LHR-HHC"
    assert hand is not None and hand.T_vr_device.translation_m[0] == 2.0


def test_a_missing_serial_is_named_with_the_devices_seen() -> None:
    poses = {"LHR-OTHER": _pose("LHR-OTHER", "tracker", 1.0)}
    selection = DeviceSelection("", "LHR-HAND")
    assert selection.pick(poses) == (None, None)
    with pytest.raises(DeviceNotFoundError,
                       match=r"hand tracker 'LHR-HAND' not found; devices seen: LHR-OTHER"):
        selection.require(poses)


def test_static_source_reports_the_configured_poses() -> None:
    s = np.sqrt(0.5)
    source = StaticSource(["LHR-HAND"], [1.0, 1.1, 0.4, 0.0, 0.0, s, s])
    pose = source.poll(5)["LHR-HAND"]
    assert np.allclose(pose.T_vr_device.translation_m, [1.0, 1.1, 0.4]) and pose.stamp_ns == 5
    assert np.allclose(pose.T_vr_device.apply([1.0, 0.0, 0.0]), [1.0, 2.1, 0.4])
    with pytest.raises(VrConfigError, match="7 per device"):
        StaticSource(["A", "B"], [0.0] * 7)


def test_replay_source_plays_an_mcap_back_on_the_callers_clock(tmp_path: Path) -> None:
    path = tmp_path / "devices.mcap"
    with path.open("wb") as f:
        writer = Writer(f)
        schema = writer.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED)
        for i in range(11):  # 1 s of a tracker moving 0.1 m/s along x, 10 Hz
            t = 1_000_000_000 + i * 100 * MS
            writer.write_message("/vr/device/LHR-HAND", schema, {
                "header": {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "vr"},
                "pose": {"position": {"x": 0.01 * i, "y": 1.0, "z": 0.0},
                         "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
                log_time=t, publish_time=t)
        writer.finish()
    source = ReplaySource(path)
    assert "LHR-HAND" in source.description
    start = 50_000 * MS
    assert source.poll(start)["LHR-HAND"].T_vr_device.translation_m[0] == pytest.approx(0.0)
    at = source.poll(start + 450 * MS)["LHR-HAND"].T_vr_device.translation_m
    assert at[0] == pytest.approx(0.04) and at[1] == pytest.approx(1.0)
    looped = source.poll(start + 1000 * MS + 1 + 250 * MS)["LHR-HAND"]
    assert looped.T_vr_device.translation_m[0] == pytest.approx(0.02)


def test_replay_of_a_missing_file_says_why(tmp_path: Path) -> None:
    with pytest.raises(DeviceUnavailableError, match="cannot replay device poses"):
        ReplaySource(tmp_path / "absent.mcap")


@pytest.mark.skipif(openvr.isRuntimeInstalled(), reason="an OpenVR runtime is installed here")
def test_openvr_without_a_runtime_says_so_and_names_the_fallbacks() -> None:
    with pytest.raises(DeviceUnavailableError, match=r"no OpenVR runtime.*devices.source:=static"):
        OpenVRSource()
    warnings: list[str] = []
    source = open_source(DeviceConfig(source="auto", static_serials=("LHR-HAND",),
                                      static_poses=(0, 0, 0, 0, 0, 0, 1)), warnings.append)
    assert isinstance(source, StaticSource) and "falling back" in warnings[0]
    with pytest.raises(DeviceUnavailableError):
        open_source(DeviceConfig(source="openvr"), warnings.append)


def test_unknown_source_is_refused_with_the_choices() -> None:
    with pytest.raises(VrConfigError, match="choose one of: auto, openvr, static, replay"):
        DeviceConfig(source="vive")
