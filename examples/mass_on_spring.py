"""A user model outside the project: a mass on an isotropic spring, no gravity.

The worked example of exucobot_bridge/README.md ("Writing a model"). Run it with
`-p model:=/path/to/mass_on_spring.py` (and `-p model_params:="[stiffness_n_m=800.0]"` to
change a parameter) on mbs_sim and on vr_sync.

The point mass (the user interaction point, UIP) sits at the MBS origin, held there by a
spring-damper in each direction; the user's push moves it, the spring brings it back. Per axis:
ω0 = sqrt(k/m), ζ = d / (2 sqrt(k m)); the defaults ring at 3.18 Hz with ζ = 0.05 and give
way 12.5 mm under a steady 5 N push.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import exudyn.graphics as graphics
from exudyn.itemInterface import (
    MarkerBodyPosition,
    MarkerNodePosition,
    NodePoint,
    ObjectConnectorCartesianSpringDamper,
    ObjectGround,
    ObjectMassPoint,
    VObjectMassPoint,
)

from exucobot_bridge.model.model_build import ModelBuild
from exucobot_bridge.model.model_params import read_float_params, require_positive

NAME = "mass_on_spring"
DEFAULTS = {"mass_kg": 1.0, "stiffness_n_m": 400.0, "damping_ns_m": 2.0}


def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
    # unknown or non-numeric parameters are refused, naming them (read_float_params)
    p = read_float_params(params, DEFAULTS, NAME)
    require_positive(p, ("mass_kg", "stiffness_n_m", "damping_ns_m"), NAME)
    k, d = p["stiffness_n_m"], p["damping_ns_m"]

    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    node = mbs.AddNode(NodePoint(referenceCoordinates=[0.0, 0.0, 0.0]))
    mbs.AddObject(ObjectMassPoint(
        mass=p["mass_kg"], nodeNumber=node,
        visualization=VObjectMassPoint(
            graphicsData=[graphics.Sphere(radius=0.03, color=graphics.color.orange)])))
    anchor = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    uip = mbs.AddMarker(MarkerNodePosition(nodeNumber=node))
    mbs.AddObject(ObjectConnectorCartesianSpringDamper(
        markerNumbers=[anchor, uip], stiffness=[k, k, k], damping=[d, d, d]))
    # the UIP marker is all the framework needs: it adds the user's force there, the solver,
    # real-time pacing and every ROS message
    return ModelBuild(uip_marker=uip, name="mass on a spring",
                      initial_state="at rest at the MBS origin")
