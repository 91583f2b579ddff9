"""3-D point mass on a Cartesian spring-damper to ground: a second model for the interface.

A mass point hangs from its anchor (MBS origin) on springs of stiffness k_x, k_y, k_z and
dampers d_x, d_y, d_z; gravity acts along -z and the mass starts at rest in its static
equilibrium, z = -m g / k_z. The UIP is the mass (a node marker, unlike the pendulum's body
marker). Per axis: ω0 = sqrt(k/m), ζ = d / (2 sqrt(k m)), static deflection under force F: F/k.

Parameters (all optional): mass_kg, stiffness_x_n_m, stiffness_y_n_m, stiffness_z_n_m,
damping_x_ns_m, damping_y_ns_m, damping_z_ns_m, gravity_m_s2.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import exudyn.graphics as graphics
from exudyn.itemInterface import (
    LoadForceVector,
    MarkerBodyPosition,
    MarkerNodePosition,
    NodePoint,
    ObjectConnectorCartesianSpringDamper,
    ObjectGround,
    ObjectMassPoint,
    VObjectMassPoint,
)

from exucobot_bridge.model.model_build import ModelBuild
from exucobot_bridge.model.model_params import (
    read_float_params,
    require_non_negative,
    require_positive,
)

NAME = "mass_spring_damper"
DEFAULTS: dict[str, float] = {
    "mass_kg": 2.0,
    "stiffness_x_n_m": 200.0,
    "stiffness_y_n_m": 200.0,
    "stiffness_z_n_m": 400.0,
    "damping_x_ns_m": 4.0,
    "damping_y_ns_m": 4.0,
    "damping_z_ns_m": 8.0,
    "gravity_m_s2": 9.81,
}
AXES = ("x", "y", "z")


def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
    p = read_float_params(params, DEFAULTS, NAME)
    require_positive(p, ("mass_kg", *(f"stiffness_{a}_n_m" for a in AXES)), NAME)
    require_non_negative(p, ("gravity_m_s2", *(f"damping_{a}_ns_m" for a in AXES)), NAME)
    mass = p["mass_kg"]
    stiffness = [p[f"stiffness_{a}_n_m"] for a in AXES]
    damping = [p[f"damping_{a}_ns_m"] for a in AXES]
    rest_z_m = -mass * p["gravity_m_s2"] / stiffness[2]

    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    node = mbs.AddNode(NodePoint(referenceCoordinates=[0.0, 0.0, rest_z_m]))
    mbs.AddObject(
        ObjectMassPoint(
            mass=mass,
            nodeNumber=node,
            visualization=VObjectMassPoint(
                graphicsData=[graphics.Sphere(radius=0.03, color=graphics.color.blue)]
            ),
        )
    )
    anchor = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    uip = mbs.AddMarker(MarkerNodePosition(nodeNumber=node))
    mbs.AddObject(
        ObjectConnectorCartesianSpringDamper(
            markerNumbers=[anchor, uip], stiffness=stiffness, damping=damping
        )
    )
    mbs.AddLoad(LoadForceVector(markerNumber=uip, loadVector=[0.0, 0.0, -mass * p["gravity_m_s2"]]))
    return ModelBuild(
        uip_marker=uip,
        name="3-D mass-spring-damper",
        initial_state=f"at rest in static equilibrium, z = {rest_z_m:.4f} m",
    )
