"""The web viewer's protocol (JSON text over the WebSocket ``/ws``).

Server → page:

* ``scene`` (once, on connect): ``items`` (:mod:`~exucobot_vr.web.scene_export`), ``view``
  (the desktop camera: ``ViewConfig``'s rotation, center_m, zoom_m, max_scene_size_m, colours)
  and ``page_stale_after_s``.
* ``frame`` (each frame tick): ``seq``, the shown state's ``step``, ``stamp_ns`` (its publish
  stamp, wall clock, ns) and ``sim_time_s``; ``stale`` and ``stale_text``; ``world_from_mbs``
  (where the MBS frame sits in the page's world: the VR frame, y up, once the model is placed);
  ``poses``: each item's pose in the MBS frame, or null while it is hidden; ``frames``: the
  tracking chain's frames in the world (``robot_base``). A pose is 12 numbers: the rotation
  row-major, then the translation (m).

Page → server:

* ``shown``: ``seq`` and ``stamp_ns`` of a frame the page drew, ``shown_unix_ns`` when (its
  requestAnimationFrame / XR frame time on the wall clock): the latency figures.
* ``registration``: ``controller``, the pose of the controller's tip touching the knob in the
  XR space (``local-floor``): ``{"position_m": [x, y, z], "orientation_xyzw": [x, y, z, w]}``,
  and ``touch``: ``"tip"`` (a controller's tip on the knob's surface) or ``"pinch"`` (a hand
  holding it) (:mod:`~exucobot_vr.web.registration`).
* ``devices``: ``poses``, the tracked devices in the XR space by name (one of
  ``DEVICE_NAMES``), each a pose as above; published, registered, as ROS topics.

Server → page, besides: ``registration`` with ``accepted`` and ``text`` (the reason of a
refusal, or the registered robot base).

Anything else (not JSON, not an object, an unknown type, wrong fields) is a
:class:`ClientMessageError`; the server drops the client that sent it.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from exucobot_vr.errors import ExucobotVrError
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.scene_export import DECIMALS, ExportedScene

PROTOCOL_VERSION = 1
WORLD_FROM_MBS_UNPLACED = RigidTransform(
    np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]), np.zeros(3))
"""Before the model is placed in the VR frame: MBS z (against gravity) is the world's y (up)."""
CLIENT_TYPES = ("shown", "registration", "devices")
DEVICE_NAMES = ("headset", "controller_left", "controller_right", "hand_left", "hand_right")


class ClientMessageError(ExucobotVrError):
    """A client's message is not one of the protocol's; the message says what is wrong."""


def pose_numbers(T: RigidTransform) -> list[float]:
    """12 numbers: rotation row-major, translation (m)."""
    values = np.concatenate([T.rotation.reshape(-1), T.translation_m])
    return [float(v) for v in np.round(values, DECIMALS)]


def scene_message(scene: ExportedScene, view: ViewConfig, page_stale_after_s: float) -> str:
    return json.dumps({
        "type": "scene", "version": PROTOCOL_VERSION, "items": scene.items,
        "view": {"rotation": list(view.rotation), "center_m": list(view.center_m),
                 "zoom_m": view.zoom_m, "max_scene_size_m": view.max_scene_size_m,
                 "background_rgba": list(view.background_rgba),
                 "stale_background_rgba": list(view.stale_background_rgba)},
        "page_stale_after_s": page_stale_after_s,
    }, separators=(",", ":"))


@dataclass(frozen=True)
class FrameContent:
    """What one frame shows: the state (step, stamp_ns, sim_time_s; step -1 before the first),
    stale and why, the item poses in the MBS frame, the MBS frame and the chain's frames in
    the world."""

    seq: int
    step: int
    stamp_ns: int
    sim_time_s: float
    stale: bool
    stale_text: str
    poses: Mapping[str, RigidTransform | None]
    world_from_mbs: RigidTransform
    frames: Mapping[str, RigidTransform]


def frame_message(frame: FrameContent) -> str:
    return json.dumps({
        "type": "frame", "seq": frame.seq, "step": frame.step, "stamp_ns": frame.stamp_ns,
        "sim_time_s": round(frame.sim_time_s, 9), "stale": frame.stale,
        "stale_text": frame.stale_text, "world_from_mbs": pose_numbers(frame.world_from_mbs),
        "poses": {name: None if T is None else pose_numbers(T)
                  for name, T in frame.poses.items()},
        "frames": {name: pose_numbers(T) for name, T in frame.frames.items()},
    }, separators=(",", ":"))


@dataclass(frozen=True)
class ShownFrame:
    """The page drew frame ``seq`` (state stamped ``stamp_ns``) at ``shown_unix_ns``."""

    seq: int
    stamp_ns: int
    shown_unix_ns: int


TOUCHES = ("tip", "pinch")


@dataclass(frozen=True)
class RegistrationRequest:
    """The controller tip's pose (XR space) while it touches the knob; ``touch``: 'tip' (on the
    knob's surface) or 'pinch' (a hand around it)."""

    controller_xr: RigidTransform
    touch: str = "tip"


@dataclass(frozen=True)
class DevicePoses:
    """Tracked devices in the XR space, by name."""

    poses_xr: Mapping[str, RigidTransform]


ClientMessage = ShownFrame | RegistrationRequest | DevicePoses


def registration_message(accepted: bool, text: str) -> str:
    return json.dumps({"type": "registration", "accepted": accepted, "text": text})


def _int_field(message: Mapping[str, Any], name: str) -> int:
    value = message.get(name)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ClientMessageError(f"'{message.get('type')}' message: field '{name}' must be a "
                                 f"non-negative integer, got {value!r}"[:200])
    return value


def _pose_field(value: Any, what: str) -> RigidTransform:
    if not isinstance(value, dict):
        raise ClientMessageError(f"{what} must be an object with position_m and "
                                 f"orientation_xyzw, got {value!r}"[:200])
    position, orientation = value.get("position_m"), value.get("orientation_xyzw")
    if not (isinstance(position, list) and len(position) == 3
            and isinstance(orientation, list) and len(orientation) == 4
            and all(isinstance(v, int | float) and not isinstance(v, bool)
                    for v in (*position, *orientation))):
        raise ClientMessageError(f"{what}: position_m must be 3 numbers and orientation_xyzw 4, "
                                 f"got {value!r}"[:200])
    try:
        return RigidTransform.from_quaternion(position, orientation)
    except ValueError as exc:
        raise ClientMessageError(f"{what}: {exc}"[:200]) from exc


def parse_client_message(text: str | bytes) -> ClientMessage:
    """Raises ClientMessageError saying what is wrong (binary, not JSON, unknown type, ...)."""
    if isinstance(text, bytes):
        raise ClientMessageError(f"a binary message ({len(text)} bytes); the protocol is JSON "
                                 "text")
    try:
        message = json.loads(text)
    except ValueError as exc:
        raise ClientMessageError(f"not JSON: {text[:60]!r}") from exc
    if not isinstance(message, dict):
        raise ClientMessageError(f"not a JSON object: {text[:60]!r}")
    kind = message.get("type")
    if kind not in CLIENT_TYPES:
        raise ClientMessageError(f"unknown message type {kind!r}"[:120]
                                 + f"; the page sends one of: {', '.join(CLIENT_TYPES)}")
    if kind == "registration":
        touch = message.get("touch", "tip")
        if touch not in TOUCHES:
            raise ClientMessageError(f"registration: touch {str(touch)[:20]!r} is not one of: "
                                     f"{', '.join(TOUCHES)}")
        return RegistrationRequest(_pose_field(message.get("controller"),
                                               "registration: controller"), touch)
    if kind == "devices":
        poses = message.get("poses")
        if not isinstance(poses, dict) or not set(poses) <= set(DEVICE_NAMES):
            raise ClientMessageError(f"devices: poses must map names among "
                                     f"{', '.join(DEVICE_NAMES)} to poses, got "
                                     f"{str(poses)[:80]}")
        return DevicePoses({name: _pose_field(value, f"devices: {name}")
                            for name, value in poses.items()})
    return ShownFrame(_int_field(message, "seq"), _int_field(message, "stamp_ns"),
                      _int_field(message, "shown_unix_ns"))
