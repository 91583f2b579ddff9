"""What a user model's ``build(mbs, params)`` returns: the programming interface's contract.

A user model is a plain Python module exposing::

    def build(mbs: exudyn.MainSystem, params: Mapping[str, object]) -> ModelBuild

``build`` adds its nodes, objects, markers and loads (gravity included) to ``mbs`` and returns
the marker of the user interaction point (UIP). It must not call ``mbs.Assemble()``, add the
user's force, sensors or a pre-step user function, or import ROS: the framework
(:class:`~exucobot_bridge.model.interactive_model.InteractiveModel`) does those.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from exucobot_bridge.frames.rotation import as_rotation_matrix

PreStepHook = Callable[[float], None]
"""Called before every integration step with the time (s) that step will reach (Exudyn passes
the end time of the step to its PreStepUserFunction; the first call gets one step size)."""


@dataclass(frozen=True)
class ModelBuild:
    """Result of a model's ``build``.

    ``rotation_base_from_mbs`` accepts any 3x3 array-like and is stored as nested tuples.
    """

    uip_marker: int
    """Exudyn marker number at the UIP; a position-capable marker on a body
    (MarkerBodyRigid, MarkerBodyPosition, MarkerBodyMass) or a node
    (MarkerNodeRigid, MarkerNodePosition)."""
    name: str = ""
    """Short human-readable name for logs."""
    rotation_base_from_mbs: tuple[tuple[float, ...], ...] | None = None
    """Rotation MBS frame -> robot base frame (v_base = R v_mbs); None = identity, i.e. the MBS
    was built with the robot base's orientation (thesis §3.3.1)."""
    graphics: tuple[Any, ...] = field(default=())
    """Extra Exudyn graphicsData (e.g. ``exudyn.graphics.CheckerBoard(...)``) shown on a ground
    object for rendering only (VR mirror); bodies carry their own graphics."""
    pre_step: PreStepHook | None = None
    """Optional model hook called before every step (see PreStepHook), e.g. a driven input."""
    initial_state: str = "at rest"
    """One-line description of the initial state for logs (the UIP's initial position is read
    from the assembled system, not repeated here)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "uip_marker", int(self.uip_marker))
        if self.rotation_base_from_mbs is not None:
            rotation = as_rotation_matrix(self.rotation_base_from_mbs, "rotation_base_from_mbs")
            object.__setattr__(self, "rotation_base_from_mbs", tuple(map(tuple, rotation.tolist())))
        object.__setattr__(self, "graphics", tuple(self.graphics))

    def rotation_matrix(self) -> np.ndarray:
        """R_base_from_mbs as a 3x3 array (identity when not given)."""
        if self.rotation_base_from_mbs is None:
            return np.eye(3)
        return np.array(self.rotation_base_from_mbs)


def rotation_or_none(value: ArrayLike | None) -> tuple[tuple[float, ...], ...] | None:
    """Helper for models: a validated nested-tuple rotation, or None."""
    if value is None:
        return None
    return tuple(map(tuple, as_rotation_matrix(value, "rotation_base_from_mbs").tolist()))
