from __future__ import annotations

import json

import numpy as np
import pytest

from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.scene_export import ExportedScene
from exucobot_vr.web.viewer_messages import (
    ClientMessageError,
    DevicePoses,
    FrameContent,
    RegistrationRequest,
    ShownFrame,
    frame_message,
    parse_client_message,
    scene_message,
)


def test_a_frame_carries_each_pose_as_rotation_rows_then_translation() -> None:
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    content = FrameContent(seq=7, step=123, stamp_ns=1_797_000_000_123_456_789, sim_time_s=1.5,
                           stale=False, stale_text="",
                           poses={"object 1": RigidTransform(rotation, np.array([1, 2, 3.0])),
                                  "hand": None},
                           world_from_mbs=RigidTransform.identity(), frames={})
    message = json.loads(frame_message(content))
    assert message["poses"]["object 1"] == [0, -1, 0, 1, 0, 0, 0, 0, 1, 1, 2, 3]
    assert message["poses"]["hand"] is None
    assert message["stamp_ns"] == 1_797_000_000_123_456_789  # an exact integer in the JSON
    assert (message["type"], message["seq"], message["step"]) == ("frame", 7, 123)


def test_the_scene_message_carries_the_desktop_view() -> None:
    message = json.loads(scene_message(ExportedScene(items=[]), ViewConfig(zoom_m=0.5), 1.0))
    assert message["view"]["zoom_m"] == 0.5
    assert message["view"]["rotation"] == list(ViewConfig().rotation)


def test_a_shown_report_is_parsed() -> None:
    text = '{"type": "shown", "seq": 3, "stamp_ns": 10, "shown_unix_ns": 25}'
    assert parse_client_message(text) == ShownFrame(3, 10, 25)


@pytest.mark.parametrize(("text", "message"), [
    (b"\x00\x01", r"a binary message \(2 bytes\)"),
    ("hello", r"not JSON: 'hello'"),
    ("[1, 2]", r"not a JSON object"),
    ('{"type": "teleport"}', r"unknown message type 'teleport'; the page sends one of: shown"),
    ('{"type": "shown", "seq": -1, "stamp_ns": 0, "shown_unix_ns": 0}',
     r"field 'seq' must be a non-negative integer, got -1"),
    ('{"type": "shown", "seq": 1, "stamp_ns": "soon", "shown_unix_ns": 0}',
     r"field 'stamp_ns' must be a non-negative integer, got 'soon'"),
])
def test_a_message_outside_the_protocol_is_refused_saying_why(text: str | bytes,
                                                              message: str) -> None:
    with pytest.raises(ClientMessageError, match=message):
        parse_client_message(text)


def test_a_registration_carries_the_controllers_pose() -> None:
    request = parse_client_message(json.dumps({"type": "registration", "controller": {
        "position_m": [0.3, 1.1, -0.6], "orientation_xyzw": [0.0, 0.0, 0.0, 1.0]}}))
    assert isinstance(request, RegistrationRequest) and request.touch == "tip"
    assert np.allclose(request.controller_xr.translation_m, [0.3, 1.1, -0.6])


def test_a_registration_with_an_unknown_kind_of_touch_is_refused() -> None:
    with pytest.raises(ClientMessageError, match=r"registration: touch 'kick' is not one of: "
                                                 r"tip, pinch"):
        parse_client_message(json.dumps({"type": "registration", "touch": "kick", "controller": {
            "position_m": [0, 1, 2], "orientation_xyzw": [0, 0, 0, 1]}}))


@pytest.mark.parametrize(("controller", "message"), [
    (None, r"registration: controller must be an object"),
    ({"position_m": [0, 1], "orientation_xyzw": [0, 0, 0, 1]},
     r"position_m must be 3 numbers and orientation_xyzw 4"),
    ({"position_m": [0, 1, 2], "orientation_xyzw": [0, 0, 0, 3]}, r"must have unit norm"),
    ({"position_m": [0, 1, True], "orientation_xyzw": [0, 0, 0, 1]},
     r"position_m must be 3 numbers"),
])
def test_a_malformed_registration_is_refused_saying_why(controller: object,
                                                        message: str) -> None:
    with pytest.raises(ClientMessageError, match=message):
        parse_client_message(json.dumps({"type": "registration", "controller": controller}))


def test_device_poses_outside_the_known_names_are_refused() -> None:
    pose = {"position_m": [0, 1, 2], "orientation_xyzw": [0, 0, 0, 1]}
    parsed = parse_client_message(json.dumps({"type": "devices",
                                              "poses": {"controller_left": pose}}))
    assert isinstance(parsed, DevicePoses) and set(parsed.poses_xr) == {"controller_left"}
    with pytest.raises(ClientMessageError, match=r"devices: poses must map names among headset"):
        parse_client_message(json.dumps({"type": "devices", "poses": {"tail": pose}}))
