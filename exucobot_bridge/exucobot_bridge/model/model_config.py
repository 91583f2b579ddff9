"""Framework-side configuration of an interactive model (validated, immutable)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from exucobot_bridge.errors import ConfigError

AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class ModelConfig:
    """Integration and interaction settings shared by every model.

    Defaults are the thesis's final script: 1 ms steps, generalised-α with spectral radius 0.5.
    """

    step_size_s: float = 1e-3
    """Fixed integration step, s; in (0, 0.1]."""
    spectral_radius: float = 0.5
    """Generalised-α spectral radius at infinity, in [0, 1] (1 = no numerical damping)."""
    locked_axes: tuple[str, ...] = ()
    """MBS-frame axes ('x', 'y', 'z') along which the user's force is zeroed before it is
    applied at the UIP (the thesis locked x this way). Force zeroing only: no constraint is
    added, so the UIP can still move along a locked axis through the model's own dynamics
    (a pendulum starting at rest in the yz-plane stays in it)."""
    newton_relative_tolerance: float = 1e-8
    """Exudyn Newton relative tolerance; > 0."""
    newton_absolute_tolerance: float = 1e-10
    """Exudyn Newton absolute tolerance; > 0."""
    modified_newton: bool = True
    """Reuse the Jacobian between steps (Exudyn updates it when Newton stalls); about twice as
    fast as full Newton for the pendulum with the same result to the tolerance."""

    def __post_init__(self) -> None:
        for name in (
            "step_size_s",
            "spectral_radius",
            "newton_relative_tolerance",
            "newton_absolute_tolerance",
        ):
            value = getattr(self, name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ConfigError(f"{name} must be a finite number, got {value!r}")
        if not 0.0 < self.step_size_s <= 0.1:
            raise ConfigError(f"step_size_s must be in (0, 0.1] s, got {self.step_size_s}")
        if not 0.0 <= self.spectral_radius <= 1.0:
            raise ConfigError(f"spectral_radius must be in [0, 1], got {self.spectral_radius}")
        if self.newton_relative_tolerance <= 0.0 or self.newton_absolute_tolerance <= 0.0:
            raise ConfigError("newton_relative_tolerance and newton_absolute_tolerance must be > 0")
        axes = tuple(self.locked_axes)
        for axis in axes:
            if axis not in AXIS_NAMES:
                raise ConfigError(
                    f"locked_axes: unknown axis {axis!r}; choose from: {', '.join(AXIS_NAMES)}"
                )
        if len(set(axes)) != len(axes):
            raise ConfigError(f"locked_axes has a duplicate axis: {axes}")
        object.__setattr__(self, "locked_axes", axes)

    @property
    def force_mask(self) -> tuple[float, float, float]:
        """1.0 for a free axis, 0.0 for a locked one (MBS frame)."""
        x, y, z = (0.0 if axis in self.locked_axes else 1.0 for axis in AXIS_NAMES)
        return (x, y, z)
