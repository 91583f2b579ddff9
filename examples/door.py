"""A door for exuCobot, written from the README's "Writing a model": a slab hinged about the
vertical axis through the MBS origin, a torsional spring and damper at the hinge, the knob
(the UIP) at its free edge, `width_m` along x. Light and springy by default (1 kg, 0.4 m,
4 N·m/rad: about 1.4 Hz), it asks more than the robot can render from a push of a few
newtons along y.

Use: `-p model:=/path/to/door.py` (and e.g. `-p model_params:="[mass_kg=2.0]"`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    MarkerBodyRigid,
    ObjectConnectorRigidBodySpringDamper,
    ObjectGround,
    ObjectJointGeneric,
    VObjectConnectorRigidBodySpringDamper,
)
from exudyn.rigidBodyUtilities import InertiaCuboid

from exucobot_bridge.model.model_build import ModelBuild
from exucobot_bridge.model.model_params import read_float_params, require_positive

NAME = "door"
DEFAULTS = {"mass_kg": 1.0, "width_m": 0.4, "stiffness_nm_rad": 4.0, "damping_nms_rad": 0.05}
THICKNESS_M, HEIGHT_M = 0.02, 0.3


def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
    p = read_float_params(params, DEFAULTS, NAME)
    require_positive(p, ("mass_kg", "width_m", "stiffness_nm_rad", "damping_nms_rad"), NAME)
    width = p["width_m"]
    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    slab = mbs.CreateRigidBody(
        referencePosition=[width / 2, 0.0, 0.0],
        inertia=InertiaCuboid(density=p["mass_kg"] / (width * THICKNESS_M * HEIGHT_M),
                              sideLengths=[width, THICKNESS_M, HEIGHT_M]),
        nodeType=exu.NodeType.RotationEulerParameters)
    on_ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))
    on_slab = mbs.AddMarker(MarkerBodyRigid(bodyNumber=slab, localPosition=[-width / 2, 0, 0]))
    # the hinge: every axis held but the rotation about z
    mbs.AddObject(ObjectJointGeneric(markerNumbers=[on_ground, on_slab],
                                     constrainedAxes=[1, 1, 1, 1, 1, 0]))
    stiffness, damping = np.zeros((6, 6)), np.zeros((6, 6))
    stiffness[5, 5], damping[5, 5] = p["stiffness_nm_rad"], p["damping_nms_rad"]
    mbs.AddObject(ObjectConnectorRigidBodySpringDamper(
        markerNumbers=[on_ground, on_slab], stiffness=stiffness.tolist(),
        damping=damping.tolist(), visualization=VObjectConnectorRigidBodySpringDamper(show=False)))
    uip = mbs.AddMarker(MarkerBodyRigid(bodyNumber=slab, localPosition=[width / 2, 0.0, 0.0]))
    return ModelBuild(uip_marker=uip, name="door", initial_state="closed, at rest")
