"""RoomConfig: floor, walls and tables the VR user sees (the HMD is opaque; thesis §6.1.2).

All coordinates are in the *room* frame (see :mod:`exucobot_vr.tracking.tracking_config`: z up,
``p_room = rotation_room_vr @ (p_vr - vr_position_correction_m)``), m. The defaults are the
thesis lab (Institute of Mechatronics, Innsbruck; ``createEnvironment`` of the original), with
the original's robot-base-relative values resolved for its HHC constants: robot base at
[-2.24436, -0.103172, 0.788307] in the room frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from exucobot_vr.errors import VrConfigError

TABLE_FIELDS = 8
"""Numbers per table in ``tables_room_m``: corner x, y, z (bottom, min corner), size x, y, z,
top thickness, leg thickness (m)."""


@dataclass(frozen=True)
class Table:
    corner_room_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    top_thickness_m: float
    leg_thickness_m: float


@dataclass(frozen=True)
class RoomConfig:
    """The room; ``show`` False draws nothing of it."""

    show: bool = True
    floor_room_m: tuple[float, float, float, float, float] = (
        -3.24436, 1.0, -1.043172, 2.0, 0.0)
    """Floor rectangle: x_min, x_max, y_min, y_max, z (m)."""
    wall_height_m: float = 3.0
    """Walls along the floor's edges, this high (0: no walls)."""
    tables_room_m: tuple[float, ...] = (
        -2.54436, -0.503172, 0.008307, 1.2, 0.8, 0.78, 0.1, 0.08,    # robot table
        -1.34436, -1.043172, 0.008307, 2.0, 1.0, 0.72, 0.025, 0.045,  # side table
    )
    """Tables, :data:`TABLE_FIELDS` numbers each (axis-parallel, as in the original)."""

    def __post_init__(self) -> None:
        floor = np.asarray(self.floor_room_m, dtype=float)
        if floor.shape != (5,) or not np.all(np.isfinite(floor)):
            raise VrConfigError("room.floor_room_m must be 5 finite numbers "
                                f"[x_min, x_max, y_min, y_max, z], got {list(self.floor_room_m)}")
        if floor[0] >= floor[1] or floor[2] >= floor[3]:
            raise VrConfigError(f"room.floor_room_m {list(self.floor_room_m)}: x_min < x_max and "
                                "y_min < y_max are required")
        if not np.isfinite(self.wall_height_m) or self.wall_height_m < 0.0:
            raise VrConfigError(f"room.wall_height_m={self.wall_height_m!r} must be >= 0")
        if len(self.tables_room_m) % TABLE_FIELDS:
            raise VrConfigError(f"room.tables_room_m has {len(self.tables_room_m)} numbers; it "
                                f"takes {TABLE_FIELDS} per table (corner x y z, size x y z, top "
                                "thickness, leg thickness)")
        for index, table in enumerate(self.tables()):
            values = np.array([*table.corner_room_m, *table.size_m, table.top_thickness_m,
                               table.leg_thickness_m])
            if not np.all(np.isfinite(values)) or min(*table.size_m) <= 0.0:
                raise VrConfigError(f"room.tables_room_m table {index}: sizes must be > 0 and "
                                    f"all values finite, got {values.tolist()}")
            if not 0.0 < table.top_thickness_m < table.size_m[2]:
                raise VrConfigError(f"room.tables_room_m table {index}: top thickness "
                                    f"{table.top_thickness_m} must be within (0, height)")
            if not 0.0 < 2 * table.leg_thickness_m <= min(table.size_m[:2]):
                raise VrConfigError(f"room.tables_room_m table {index}: leg thickness "
                                    f"{table.leg_thickness_m} does not fit the table top")

    def tables(self) -> list[Table]:
        values = self.tables_room_m
        out = []
        for i in range(0, len(values), TABLE_FIELDS):
            v = [float(x) for x in values[i:i + TABLE_FIELDS]]
            out.append(Table((v[0], v[1], v[2]), (v[3], v[4], v[5]), v[6], v[7]))
        return out

    def floor_corners_room_m(self) -> NDArray[np.float64]:
        """(4, 3) floor corners, counter-clockwise seen from above."""
        x0, x1, y0, y1, z = (float(v) for v in self.floor_room_m)
        return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
