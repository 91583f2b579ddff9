"""Exudyn graphics of the room (floor, walls, tables), in the room frame."""

from __future__ import annotations

from typing import Any

import exudyn.graphics as graphics
import numpy as np

from exucobot_vr.scene.room_config import RoomConfig

FLOOR_COLOR = [0.75, 0.75, 0.75, 1.0]
FLOOR_ALTERNATE = [0.65, 0.65, 0.65, 1.0]
WALL_COLOR = [0.95, 0.95, 0.92, 1.0]
TABLE_TOP_COLOR = [0.45, 0.35, 0.25, 1.0]
TABLE_LEG_COLOR = [0.7, 0.7, 0.7, 1.0]


def room_graphics(room: RoomConfig) -> list[Any]:
    """Graphics data (room frame) for the floor, the walls and the tables; empty if not shown."""
    if not room.show:
        return []
    corners = room.floor_corners_room_m()
    size_x = corners[1, 0] - corners[0, 0]
    size_y = corners[2, 1] - corners[1, 1]
    out: list[Any] = [graphics.Quad(corners.tolist(), FLOOR_COLOR, nTiles=max(1, int(size_x)),
                                    nTilesY=max(1, int(size_y)), alternatingColor=FLOOR_ALTERNATE)]
    if room.wall_height_m > 0.0:
        up = np.array([0.0, 0.0, room.wall_height_m])
        for i in range(4):
            a, b = corners[i], corners[(i + 1) % 4]
            out.append(graphics.Quad([a.tolist(), b.tolist(), (b + up).tolist(), (a + up).tolist()],
                                     WALL_COLOR))
    for table in room.tables():
        x, y, z = table.corner_room_m
        dx, dy, dz = table.size_m
        leg_height = dz - table.top_thickness_m
        out.append(graphics.Brick(
            centerPoint=[x + dx / 2, y + dy / 2, z + leg_height + table.top_thickness_m / 2],
            size=[dx, dy, table.top_thickness_m], color=TABLE_TOP_COLOR))
        t = table.leg_thickness_m
        for lx in (x + t / 2, x + dx - t / 2):
            for ly in (y + t / 2, y + dy - t / 2):
                out.append(graphics.Brick(centerPoint=[lx, ly, z + leg_height / 2],
                                          size=[t, t, leg_height], color=TABLE_LEG_COLOR))
    return out
