"""Hanging chain of point masses joined by rigid links: a larger model for the VR benchmark.

``n_links`` mass points (``link_mass_kg`` each) hang from the MBS origin, each ``link_length_m``
below the previous one, kept at that distance by distance constraints (massless rigid links);
gravity along -z. Each mass has a viscous damper to ground (``damping_ns_m``) so a push dies
out. The UIP is the last mass. With the defaults (50 links of 2 cm) the system has 150 ode2
coordinates and 50 algebraic ones -- about 30 times the pendulum's MbsState.

Parameters (all optional): n_links, link_length_m, link_mass_kg, damping_ns_m, gravity_m_s2.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import exudyn.graphics as graphics
from exudyn.itemInterface import (
    MarkerBodyPosition,
    ObjectConnectorCartesianSpringDamper,
    ObjectGround,
    VObjectConnectorCartesianSpringDamper,
)

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.model.model_build import ModelBuild
from exucobot_bridge.model.model_params import (
    read_float_params,
    require_non_negative,
    require_positive,
)

NAME = "chain"
DEFAULTS: dict[str, float] = {
    "n_links": 50.0,
    "link_length_m": 0.02,
    "link_mass_kg": 0.05,
    "damping_ns_m": 0.05,
    "gravity_m_s2": 9.81,
}


def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
    p = read_float_params(params, DEFAULTS, NAME)
    require_positive(p, ("n_links", "link_length_m", "link_mass_kg"), NAME)
    require_non_negative(p, ("damping_ns_m", "gravity_m_s2"), NAME)
    n = int(p["n_links"])
    if n != p["n_links"] or not 1 <= n <= 500:
        raise ConfigError(f"model '{NAME}': n_links={p['n_links']} must be an integer in 1..500")
    length = p["link_length_m"]
    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    previous = ground
    last_mass = ground
    for i in range(1, n + 1):
        mass = mbs.CreateMassPoint(
            referencePosition=[0.0, 0.0, -i * length], mass=p["link_mass_kg"],
            gravity=[0.0, 0.0, -p["gravity_m_s2"]],
            graphicsDataList=[graphics.Sphere(radius=0.4 * length, color=graphics.color.red
                                              if i == n else graphics.color.steelblue,
                                              nTiles=8)])
        mbs.CreateDistanceConstraint(itemNumbers=[previous, mass], distance=length)
        if p["damping_ns_m"] > 0.0:
            on_ground = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground,
                                                         localPosition=[0.0, 0.0, -i * length]))
            on_mass = mbs.AddMarker(MarkerBodyPosition(bodyNumber=mass))
            mbs.AddObject(ObjectConnectorCartesianSpringDamper(
                markerNumbers=[on_ground, on_mass], stiffness=[0.0, 0.0, 0.0],
                damping=[p["damping_ns_m"]] * 3,
                visualization=VObjectConnectorCartesianSpringDamper(show=False)))
        previous = last_mass = mass
    uip = mbs.AddMarker(MarkerBodyPosition(bodyNumber=last_mass))
    return ModelBuild(uip_marker=uip, name=f"hanging chain of {n} links",
                      initial_state="hanging straight down at rest")
