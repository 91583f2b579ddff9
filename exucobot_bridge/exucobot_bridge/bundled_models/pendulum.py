"""Spherical pendulum of the thesis (§2.4.2, final script ``example4_1.py``).

Massless rod of 0.5 m, 6 kg tip sphere (radius 3 cm, as the red interaction sphere on the
robot), spherical joint at the pivot in the MBS origin, rotational damping 1 N·m·s/rad about each
axis at the pivot, gravity 9.81 m/s² along -z. The UIP is the tip centre, initially at
[0, 0, -0.5] m. Two rotational degrees of freedom swing the tip (plus the irrelevant spin
about the rod).

Linearised about the rest position, per swing plane:
    I θ'' + c θ' + m g l θ = 0,  I = m l² + 2/5 m r²  (the sphere's own inertia is kept),
    ω0 = sqrt(m g l / I), ζ = c / (2 sqrt(I m g l)) ≈ 0.075, T ≈ 1.42 s
(thesis Fig. 3.10: quasi-period 1.4 s).

Parameters (all optional): length_m, tip_mass_kg, tip_radius_m, damping_nms_rad,
gravity_m_s2, initial_angle_x_rad and initial_angle_y_rad (initial rotation of the pendulum
about the MBS x and then y axis, at rest).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import exudyn as exu
import exudyn.graphics as graphics
import numpy as np
from exudyn.itemInterface import (
    MarkerBodyRigid,
    ObjectConnectorRigidBodySpringDamper,
    ObjectGround,
    ObjectJointGeneric,
    VObjectConnectorRigidBodySpringDamper,
)
from exudyn.rigidBodyUtilities import InertiaSphere, RotationMatrixX, RotationMatrixY

from exucobot_bridge.model.model_build import ModelBuild
from exucobot_bridge.model.model_params import (
    read_float_params,
    require_non_negative,
    require_positive,
)

NAME = "pendulum"
DEFAULTS: dict[str, float] = {
    "length_m": 0.5,
    "tip_mass_kg": 6.0,
    "tip_radius_m": 0.03,
    "damping_nms_rad": 1.0,
    "gravity_m_s2": 9.81,
    "initial_angle_x_rad": 0.0,
    "initial_angle_y_rad": 0.0,
}


class PendulumTheory(NamedTuple):
    """Small-angle linear theory of the pendulum for the given parameters."""

    inertia_pivot_kg_m2: float
    natural_frequency_rad_s: float
    damping_ratio: float
    damped_period_s: float
    log_decrement: float
    """ln of the ratio of successive amplitudes of the same sign."""


def theory(params: Mapping[str, float] | None = None) -> PendulumTheory:
    """Linearised pendulum dynamics (see the module docstring) for ``params`` over DEFAULTS."""
    p = read_float_params(params or {}, DEFAULTS, NAME)
    m, r, length = p["tip_mass_kg"], p["tip_radius_m"], p["length_m"]
    inertia = m * length**2 + 0.4 * m * r**2
    stiffness = m * p["gravity_m_s2"] * length
    omega0 = math.sqrt(stiffness / inertia)
    zeta = p["damping_nms_rad"] / (2.0 * math.sqrt(inertia * stiffness))
    omega_d = omega0 * math.sqrt(1.0 - zeta**2)
    log_decrement = 2.0 * math.pi * zeta / math.sqrt(1.0 - zeta**2)
    return PendulumTheory(inertia, omega0, zeta, 2.0 * math.pi / omega_d, log_decrement)


def build(mbs: Any, params: Mapping[str, object]) -> ModelBuild:
    p = read_float_params(params, DEFAULTS, NAME)
    require_positive(p, ("length_m", "tip_mass_kg", "tip_radius_m"), NAME)
    require_non_negative(p, ("damping_nms_rad", "gravity_m_s2"), NAME)
    length = p["length_m"]
    rotation = RotationMatrixX(p["initial_angle_x_rad"]) @ RotationMatrixY(p["initial_angle_y_rad"])

    ground = mbs.AddObject(ObjectGround(referencePosition=[0.0, 0.0, 0.0]))
    tip_graphics = [
        graphics.Sphere(radius=p["tip_radius_m"], color=graphics.color.red, nTiles=32),
        graphics.Cylinder(
            pAxis=[0.0, 0.0, 0.0], vAxis=[0.0, 0.0, length], radius=0.01, color=graphics.color.grey
        ),
    ]
    tip = mbs.CreateRigidBody(
        referencePosition=(rotation @ np.array([0.0, 0.0, -length])).tolist(),
        referenceRotationMatrix=rotation.tolist(),
        inertia=InertiaSphere(mass=p["tip_mass_kg"], radius=p["tip_radius_m"]),
        gravity=[0.0, 0.0, -p["gravity_m_s2"]],
        nodeType=exu.NodeType.RotationEulerParameters,
        graphicsDataList=tip_graphics,
    )
    # the rod is massless: the pivot is a point of the tip body, `length` above its centre
    pivot_on_ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0, 0, 0]))
    pivot_on_tip = mbs.AddMarker(MarkerBodyRigid(bodyNumber=tip, localPosition=[0, 0, length]))
    mbs.AddObject(
        ObjectJointGeneric(
            markerNumbers=[pivot_on_ground, pivot_on_tip], constrainedAxes=[1, 1, 1, 0, 0, 0]
        )
    )
    damping = np.zeros((6, 6))
    damping[3:, 3:] = np.eye(3) * p["damping_nms_rad"]
    mbs.AddObject(
        ObjectConnectorRigidBodySpringDamper(
            markerNumbers=[pivot_on_ground, pivot_on_tip],
            stiffness=np.zeros((6, 6)).tolist(),
            damping=damping.tolist(),
            visualization=VObjectConnectorRigidBodySpringDamper(show=False),
        )
    )
    uip = mbs.AddMarker(MarkerBodyRigid(bodyNumber=tip, localPosition=[0.0, 0.0, 0.0]))
    checker = graphics.CheckerBoard(point=[0.0, 0.0, -length - 0.1], size=1.5)
    return ModelBuild(
        uip_marker=uip,
        name="thesis spherical pendulum",
        graphics=(checker,),
        initial_state=(
            f"at rest, rotated {p['initial_angle_x_rad']} rad about x, "
            f"{p['initial_angle_y_rad']} rad about y"
        ),
    )
