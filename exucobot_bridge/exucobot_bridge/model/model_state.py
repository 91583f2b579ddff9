"""Value types read out of an interactive model: UIP motion and the full system state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from exucobot_bridge.read_only import read_only_copy


class UipState(NamedTuple):
    """Motion of the user interaction point in the MBS frame at ``sim_time_s``."""

    position_m: NDArray[np.float64]
    """Shape (3,), m."""
    velocity_m_s: NDArray[np.float64]
    """Shape (3,), m/s."""
    acceleration_m_s2: NDArray[np.float64]
    """Shape (3,), m/s² (from the integrator's last step; zero on a mirror, which has none)."""
    sim_time_s: float


@dataclass(frozen=True, eq=False)
class SystemStateArrays:
    """Exudyn system state (``systemData`` coordinates) for the VR mirror.

    Arrays are read-only copies; their sizes are those of the model that produced them, so a
    mirror must be built from the same model module with the same parameters.
    """

    ode2: NDArray[np.float64]
    """Second-order coordinates (positions, rotation parameters), model units."""
    ode2_t: NDArray[np.float64]
    """Their time derivatives."""
    ode1: NDArray[np.float64]
    """First-order coordinates."""
    algebraic: NDArray[np.float64]
    """Algebraic coordinates (Lagrange multipliers)."""
    data: NDArray[np.float64]
    """Data coordinates (e.g. contact states)."""
    sim_time_s: float

    @classmethod
    def from_arrays(
        cls,
        ode2: ArrayLike,
        ode2_t: ArrayLike,
        ode1: ArrayLike,
        algebraic: ArrayLike,
        data: ArrayLike,
        sim_time_s: float,
    ) -> SystemStateArrays:
        """Copy any array-likes (e.g. message fields) into a state."""
        return cls(
            read_only_copy(ode2),
            read_only_copy(ode2_t),
            read_only_copy(ode1),
            read_only_copy(algebraic),
            read_only_copy(data),
            float(sim_time_s),
        )

    def sizes(self) -> tuple[int, int, int, int, int]:
        return (
            self.ode2.size,
            self.ode2_t.size,
            self.ode1.size,
            self.algebraic.size,
            self.data.size,
        )
