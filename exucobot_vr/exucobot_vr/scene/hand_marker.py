"""Generated hand marker (no mesh file): a palm and five fingers, and the end-effector knob.

Hand frame: origin at the palm centre, fingers along +y, back of the hand towards +z (the
tracker sits on the back of the hand, its marking line along the middle finger, thesis Fig. 4.5).
"""

from __future__ import annotations

from typing import Any

import exudyn.graphics as graphics

SKIN_COLOR = [0.95, 0.8, 0.8, 1.0]
KNOB_COLOR = [0.1, 0.6, 0.9, 0.6]

_FINGERS = (  # (x offset, length) of index .. little finger, m
    (-0.027, 0.075), (-0.009, 0.082), (0.009, 0.077), (0.027, 0.062))


def hand_graphics() -> list[Any]:
    """Graphics data of a right hand, ~19 cm long, in the hand frame."""
    out: list[Any] = [graphics.Brick(centerPoint=[0.0, 0.0, 0.0], size=[0.075, 0.09, 0.025],
                                     color=SKIN_COLOR)]
    for x, length in _FINGERS:
        out.append(graphics.Cylinder(pAxis=[x, 0.045, 0.0], vAxis=[0.0, length, 0.0],
                                     radius=0.008, color=SKIN_COLOR, nTiles=12))
    out.append(graphics.Cylinder(pAxis=[-0.035, -0.02, 0.0], vAxis=[-0.04, 0.04, -0.01],
                                 radius=0.009, color=SKIN_COLOR, nTiles=12))
    return out


def knob_graphics(diameter_m: float = 0.07) -> list[Any]:
    """The knob on the flange (thesis §6.2, 70 mm sphere), drawn at the tracked end effector."""
    return [graphics.Sphere(point=[0.0, 0.0, 0.0], radius=diameter_m / 2, color=KNOB_COLOR,
                            nTiles=16)]
