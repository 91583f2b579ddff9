from __future__ import annotations

import exudyn.graphics as graphics
import numpy as np
import pytest

from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.web.scene_export import (
    GraphicsItem,
    SceneExportError,
    export_primitive,
    export_scene,
)


def test_a_brick_becomes_a_mesh_with_its_points_colours_and_triangles() -> None:
    brick = graphics.Brick(centerPoint=[1.0, 2.0, 3.0], size=[0.2, 0.4, 0.6],
                           color=[0.1, 0.6, 0.9, 1.0])
    mesh = export_primitive(brick, "brick")
    assert mesh is not None and mesh["kind"] == "mesh"
    points = np.reshape(mesh["positions"], (-1, 3))
    assert np.allclose(points.min(axis=0), [0.9, 1.8, 2.7])
    assert np.allclose(points.max(axis=0), [1.1, 2.2, 3.3])
    assert np.allclose(np.reshape(mesh["colors"], (-1, 4)), [0.1, 0.6, 0.9, 1.0])
    assert len(mesh["indices"]) % 3 == 0 and max(mesh["indices"]) < len(points)


def test_a_six_node_triangle_becomes_four_flat_ones_on_the_same_points() -> None:
    data = {"type": "TriangleList", "points": np.zeros((6, 3)), "colors": np.ones((6, 4)),
            "triangles6": [[0, 1, 2, 3, 4, 5]]}
    mesh = export_primitive(data, "curved")
    assert mesh is not None
    assert mesh["indices"] == [0, 3, 5, 3, 1, 4, 5, 4, 2, 3, 4, 5]


def test_spheres_keep_centre_radius_and_colour() -> None:
    sphere = export_primitive(graphics.Sphere(point=[0, 0, -0.5], radius=0.03,
                                              color=graphics.color.red), "tip")
    assert sphere == {"kind": "spheres", "centers": [0.0, 0.0, -0.5], "radii": [0.03],
                      "colors": [1.0, 0.0, 0.0, 1.0]}


def test_triangle_indices_outside_the_points_are_refused_naming_the_item() -> None:
    data = {"type": "TriangleList", "points": np.zeros((3, 3)), "triangles": [0, 1, 7]}
    with pytest.raises(SceneExportError, match=r"object 3 graphics 0: triangle indices outside"):
        export_scene([GraphicsItem("object 3", [data])])


def test_types_the_page_does_not_draw_are_counted_not_exported() -> None:
    scene = export_scene([GraphicsItem("label", [{"type": "Text", "text": "hi"}])])
    assert scene.items == [] and scene.skipped == {"Text": 1}


def test_the_pendulum_mirror_exports_its_body_scenery_room_hand_and_knob() -> None:
    scene = MirrorScene("pendulum", room=RoomConfig())
    names = [item["name"] for item in export_scene(scene.graphics_items()).items]
    assert {"room", "hand", "knob"} <= set(names)
    assert "object 1" in names  # the tip body: its sphere and rod
    poses = scene.item_poses()
    assert poses["room"] is None and poses["hand"] is None  # hidden until placed
    assert np.allclose(poses["object 1"].translation_m, [0.0, 0.0, -0.5])


def test_the_chains_mass_points_are_posed_where_the_state_puts_them() -> None:
    from exucobot_bridge.model import InteractiveModel

    sim = InteractiveModel.load("chain")
    sim.set_wrench([0.0, 5.0, 0.0])
    sim.step(200)
    scene = MirrorScene("chain", room=RoomConfig(show=False))
    scene.apply(sim.system_state())
    exported = export_scene(scene.graphics_items())
    poses = scene.item_poses()
    masses = [item["name"] for item in exported.items  # the model's, not the knob
              if item["primitives"][0]["kind"] == "spheres" and item["name"].startswith("object")]
    assert len(masses) >= 10
    tip = poses[masses[-1]]  # the last mass point is the UIP (red)
    assert tip is not None
    assert np.allclose(tip.translation_m, sim.uip_state().position_m, atol=1e-9)
    assert exported.items[[i["name"] for i in exported.items].index(masses[-1])][
        "primitives"][0]["colors"] == [1.0, 0.0, 0.0, 1.0]
