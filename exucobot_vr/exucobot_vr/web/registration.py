"""Registration: the headset's space (WebXR ``local-floor``) ↔ the robot base, from one touch.

Replaces the thesis's measured ``HHC_POS_IN_VR_FRAME``: the user touches the knob on the flange
with the controller's tip, standing in front of the robot and holding the controller level,
pointing at the robot (along the robot base's −x axis), and presses the trigger (or pinches
the knob with a tracked hand). The page sends the tip's pose (the target ray; a hand: the
point between thumb and index tips with the palm's orientation) in its XR space; with the end
effector's position in the robot base frame at that moment:

* the base's z axis is the XR space's up (+y; both spaces are levelled by gravity),
* the base's x axis is against the controller's pointing direction (its −z) on the floor,
* the knob's centre is the tip moved on by the knob's radius along the pointing direction (the
  tip touches the knob's surface from the +x side); a pinch holds the knob: its centre is the
  pinch,
* the base's origin follows: ``p_xr(base) = p_xr(knob) − R_xr_base · p_base(EE)``.

Refused with the reason (:class:`RegistrationError`): no end-effector position yet, a knob
farther than ``max_distance_m`` (2 m) from the robot base (not the robot's workspace: a wrong
EE reading), a controller not held level enough to give a direction, non-finite numbers.

:class:`RegistrationStore` keeps the last accepted registration in a JSON file for the next
session.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from exucobot_vr.errors import ExucobotVrError
from exucobot_vr.tracking.rigid_transform import RigidTransform

MAX_DISTANCE_M = 2.0
"""A knob farther than this from the robot base is not in the robot's workspace."""
KNOB_RADIUS_M = 0.035
"""The knob on the flange (thesis §6.2: a 70 mm sphere)."""
MIN_LEVEL = 0.5
"""The controller's pointing direction must have at least this much of its length on the floor
(within 60° of horizontal) to give the base's x axis."""
UP_XR = np.array([0.0, 1.0, 0.0])


class RegistrationError(ExucobotVrError):
    """A registration is refused; the message says why."""


@dataclass(frozen=True)
class Registration:
    """T_xr_robotbase: the robot base in the headset's XR space, and where it came from."""

    T_xr_robotbase: RigidTransform
    touch_xr_m: tuple[float, float, float]
    ee_base_m: tuple[float, float, float]
    stamp_ns: int

    def to_json(self) -> str:
        return json.dumps({
            "rotation_xr_robotbase": self.T_xr_robotbase.rotation.reshape(-1).tolist(),
            "position_xr_robotbase_m": self.T_xr_robotbase.translation_m.tolist(),
            "touch_xr_m": list(self.touch_xr_m), "ee_base_m": list(self.ee_base_m),
            "stamp_ns": self.stamp_ns}, indent=2)

    @classmethod
    def from_json(cls, text: str, source: str) -> Registration:
        try:
            data = json.loads(text)
            rotation = np.reshape(np.asarray(data["rotation_xr_robotbase"], dtype=float), (3, 3))
            position = np.asarray(data["position_xr_robotbase_m"], dtype=float).reshape(3)
            T = RigidTransform(rotation, position)
            touch = _xyz(data["touch_xr_m"])
            ee = _xyz(data["ee_base_m"])
            stamp_ns = int(data["stamp_ns"])
        except (ValueError, KeyError, TypeError) as exc:  # ConfigError is a ValueError
            raise RegistrationError(f"{source}: not a registration ({exc})") from exc
        return cls(T, touch, ee, stamp_ns)


def _xyz(values: object) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in np.asarray(values, dtype=float).reshape(3))
    return x, y, z


def register(controller_xr: RigidTransform, ee_base_m: NDArray[np.float64] | None,
             stamp_ns: int, max_distance_m: float = MAX_DISTANCE_M,
             knob_radius_m: float = KNOB_RADIUS_M) -> Registration:
    """The registration from one touch: ``controller_xr`` the tip's pose (XR space),
    ``knob_radius_m`` how far the knob's centre lies beyond it (0 for a pinch). Raises
    RegistrationError with the reason."""
    if ee_base_m is None:
        raise RegistrationError("no end-effector position yet (is the robot's pose topic "
                                "published, ee_source pose or joint_states?)")
    ee = np.asarray(ee_base_m, dtype=float).reshape(3)
    touch = controller_xr.translation_m
    if not (np.all(np.isfinite(ee)) and np.all(np.isfinite(touch))
            and np.all(np.isfinite(controller_xr.rotation))):
        raise RegistrationError("the touch or the end-effector position is not finite")
    distance_m = float(np.linalg.norm(ee))
    if distance_m > max_distance_m:
        raise RegistrationError(
            f"the knob is {distance_m:.2f} m from the robot base, farther than "
            f"{max_distance_m:g} m: not the robot's workspace (a wrong end-effector reading?)")
    pointing = -controller_xr.rotation[:, 2]
    level = pointing - UP_XR * float(pointing @ UP_XR)
    length = float(np.linalg.norm(level))
    if length < MIN_LEVEL:
        tilt_deg = math.degrees(math.acos(min(1.0, length)))
        raise RegistrationError(
            f"the controller points {tilt_deg:.0f}° out of the horizontal; hold it level "
            "(within 60°), pointing at the robot (along the robot base's -x axis)")
    toward_robot = level / length
    x_axis = -toward_robot
    y_axis = np.cross(UP_XR, x_axis)
    rotation = np.column_stack([x_axis, y_axis, UP_XR])  # columns: base axes in XR space
    knob_xr = touch + knob_radius_m * toward_robot
    position = knob_xr - rotation @ ee
    return Registration(RigidTransform(rotation, position), _xyz(touch), _xyz(ee), stamp_ns)


class RegistrationStore:
    """The last accepted registration in ``path`` (JSON), for the next session."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def load(self) -> Registration | None:
        """The stored registration, None if there is none. Raises RegistrationError for a
        file that is not one (naming it)."""
        if not self.path.is_file():
            return None
        return Registration.from_json(self.path.read_text(), str(self.path))

    def save(self, registration: Registration) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        tmp.write_text(registration.to_json())
        tmp.replace(self.path)
