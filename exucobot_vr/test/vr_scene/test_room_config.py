from __future__ import annotations

import numpy as np
import pytest

from exucobot_vr.errors import VrConfigError
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.scene.room_geometry import room_graphics
from exucobot_vr.tracking import TrackingChain, TrackingConfig


def test_thesis_lab_robot_table_is_under_the_robot_base() -> None:
    """The original placed the robot table at robotBase + [-0.3, -0.4, -0.78] (scene frame)."""
    chain = TrackingChain(TrackingConfig())
    base_room = chain.T_vr_room.inverse().apply(chain.T_vr_robotbase.translation_m)
    assert np.allclose(base_room, [-2.24436, -0.103172, 0.788307])
    table = RoomConfig().tables()[0]
    assert np.allclose(table.corner_room_m, base_room + np.array([-0.3, -0.4, -0.78]))
    top_z = table.corner_room_m[2] + table.size_m[2]
    assert abs(top_z - base_room[2]) < 0.01  # the robot stands on its table


def test_room_graphics_are_floor_four_walls_and_table_parts() -> None:
    room = RoomConfig()
    assert len(room_graphics(room)) == 1 + 4 + len(room.tables()) * 5
    assert len(room_graphics(RoomConfig(wall_height_m=0.0, tables_room_m=()))) == 1
    assert room_graphics(RoomConfig(show=False)) == []


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"floor_room_m": (1.0, 0.0, 0.0, 1.0, 0.0)}, "x_min < x_max"),
    ({"tables_room_m": (0.0,) * 7}, "8 per table"),
    ({"tables_room_m": (0, 0, 0, 1, 1, 0.7, 0.8, 0.05)}, "top thickness"),
    ({"tables_room_m": (0, 0, 0, 1, 1, 0.7, 0.05, 0.6)}, "leg thickness"),
    ({"wall_height_m": -1.0}, "wall_height_m"),
])
def test_invalid_room_names_the_problem(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(VrConfigError, match=match):
        RoomConfig(**kwargs)  # type: ignore[arg-type]
