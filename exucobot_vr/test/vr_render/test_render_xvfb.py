"""Exudyn's renderer under Xvfb draws the mirrored state: the default view stands the scene the
right way up (a hanging pendulum's tip below its pivot, judged from the picture alone), the tip
appears where the known state puts it, and the stale indication shows when states stop."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from exucobot_bridge.harness.xvfb import display_env, xvfb_display
from exucobot_bridge.model import InteractiveModel
from exucobot_vr.errors import RendererUnavailableError
from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.room_config import RoomConfig
from exucobot_vr.scene.scene_renderer import SceneRenderer
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking import RigidTransform

# the default rotation (looking along +y of the MBS frame: a swing in x shows), a smaller window
VIEW = ViewConfig(window_size_px=(640, 480), zoom_m=0.5)
TOLERANCE_PX = 20.0  # the tip sphere is 14 px in radius here; shading shifts its red centroid
PENDULUM_LENGTH_M = 0.5


def _rod_pixels(rgb: np.ndarray, u_tip: float) -> tuple[np.ndarray, np.ndarray]:
    """(v, u) of the grey rod's pixels (graphics.color.grey, shaded) in a band around the tip's
    column: the rod joins the tip to the pivot."""
    r, g, b = (rgb[:, :, i].astype(int) for i in range(3))
    grey = (abs(r - g) < 12) & (abs(g - b) < 12) & (r > 40) & (r < 200)
    band = np.zeros_like(grey)
    band[:, max(0, int(u_tip) - 12):int(u_tip) + 13] = True
    return np.nonzero(grey & band)


def _red_centroid(path: Path) -> tuple[float, float, int]:
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)
    red = (rgb[:, :, 0] > 150) & (rgb[:, :, 1] < 80) & (rgb[:, :, 2] < 80)
    ys, xs = np.nonzero(red)
    if len(xs) == 0:
        return float("nan"), float("nan"), 0
    return float(np.median(xs)), float(np.median(ys)), int(red.sum())


@pytest.fixture(scope="module")
def swung_simulation() -> InteractiveModel:
    """Built before the renderer starts: Exudyn's renderer serves the SystemContainer created
    last, so no other model may be created while it runs (vr_sync builds only the mirror)."""
    sim = InteractiveModel.load("pendulum")
    sim.set_wrench([40.0, 0.0, 0.0])
    sim.step(400)  # swung out ~0.33 m along +x
    return sim


@pytest.fixture(scope="module")
def hanging_simulation() -> InteractiveModel:
    """The pendulum at rest, hanging from its pivot in the MBS origin (gravity along -z)."""
    sim = InteractiveModel.load("pendulum")
    sim.step(10)
    return sim


@pytest.fixture(scope="module")
def renderer_and_scene(swung_simulation, hanging_simulation
                       ) -> Iterator[tuple[SceneRenderer, MirrorScene]]:
    with xvfb_display() as display, display_env(display):
        scene = MirrorScene("pendulum", room=RoomConfig(show=False))
        renderer = SceneRenderer(scene.system_container, VIEW, fps=60.0)
        renderer.start()
        try:
            yield renderer, scene
        finally:
            renderer.stop()


def _show(renderer: SceneRenderer, seconds: float = 0.3) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        renderer.frame()
        time.sleep(1 / 60)


def test_the_default_view_draws_a_hanging_pendulums_tip_below_its_pivot(
        renderer_and_scene, hanging_simulation, tmp_path: Path) -> None:
    """Judged against gravity from the picture alone (not through ViewConfig.pixel_of): the red
    tip is at the lower end of the grey rod, whose upper end is the pivot, one rod length
    above it (an upside-down view puts the rod below the tip)."""
    renderer, scene = renderer_and_scene
    scene.apply(hanging_simulation.system_state())
    renderer.set_stale(False)
    _show(renderer)
    path = renderer.save_image(tmp_path / "hanging")
    u_tip, v_tip, n_red = _red_centroid(path)
    assert n_red > 100, "no red tip drawn"
    rgb = np.asarray(Image.open(path).convert("RGB"))
    v_rod, _ = _rod_pixels(rgb, u_tip)
    assert len(v_rod) > 200, "no grey rod drawn next to the tip"
    rod_length_px = PENDULUM_LENGTH_M * VIEW.window_size_px[1] / (2.0 * VIEW.zoom_m)
    above, below = np.sum(v_rod < v_tip), np.sum(v_rod > v_tip + 20)
    v_pivot = float(np.min(v_rod))
    assert above > 10 * max(below, 1), (
        f"the rod is drawn below the tip ({above} px above, {below} px below): upside down")
    assert abs((v_tip - v_pivot) - rod_length_px) < TOLERANCE_PX, (
        f"pivot drawn {v_tip - v_pivot:.0f} px above the tip, the rod is {rod_length_px:.0f} px")


def test_tip_is_drawn_where_the_known_state_puts_it(renderer_and_scene, swung_simulation,
                                                    tmp_path: Path) -> None:
    renderer, scene = renderer_and_scene
    sim = swung_simulation
    tip_mbs = sim.uip_state().position_m
    rest_px = VIEW.pixel_of(np.array([0.0, 0.0, -0.5]))
    expected_px = VIEW.pixel_of(tip_mbs)
    assert np.hypot(expected_px[0] - rest_px[0], expected_px[1] - rest_px[1]) > 100

    scene.apply(sim.system_state())
    renderer.set_stale(False)
    _show(renderer)
    u, v, n_red = _red_centroid(renderer.save_image(tmp_path / "swung"))
    assert n_red > 100, "no red tip drawn"
    assert np.hypot(u - expected_px[0], v - expected_px[1]) < TOLERANCE_PX, (
        f"tip drawn at ({u:.0f}, {v:.0f}) px, the state puts it at "
        f"({expected_px[0]:.0f}, {expected_px[1]:.0f}) px")


def test_hand_marker_is_drawn_where_it_is_placed(renderer_and_scene, tmp_path: Path) -> None:
    renderer, scene = renderer_and_scene
    hand_mbs = np.array([-0.3, 0.0, -0.2])  # left of the pivot, in the view plane
    palm_to_viewer = np.reshape(VIEW.rotation, (3, 3))  # hand z towards the viewer, fingers up
    scene.place_hand(RigidTransform(palm_to_viewer, hand_mbs))
    try:
        _show(renderer)
        rgb = np.asarray(Image.open(renderer.save_image(tmp_path / "hand")).convert("RGB"))
    finally:
        scene.place_hand(None)
    r, g, b = (rgb[:, :, i].astype(int) for i in range(3))
    # skin, lit or in shade (r > g ~ b), not the grey rod (r = g = b), not the red tip (g << r)
    skin = (r > 60) & (r - g > 8) & (r - g < 60) & (abs(g - b) < 20) & (g > 0.6 * r)
    ys, xs = np.nonzero(skin)
    assert len(xs) > 200, "no hand drawn"
    u, v = VIEW.pixel_of(hand_mbs)
    assert abs(np.median(xs) - u) < 30 and abs(np.median(ys) - v) < 30, (
        np.median(xs), np.median(ys), u, v)


def test_stale_indication_changes_the_background_and_keeps_the_last_state(
        renderer_and_scene, tmp_path: Path) -> None:
    renderer, _ = renderer_and_scene
    renderer.set_stale(False)
    _show(renderer)
    live = np.asarray(Image.open(renderer.save_image(tmp_path / "live")).convert("RGB"))
    renderer.set_stale(True, "no MbsState for 1.2 s")
    _show(renderer)
    stale_path = renderer.save_image(tmp_path / "stale")
    stale = np.asarray(Image.open(stale_path).convert("RGB"))
    corner_live, corner_stale = live[470, 630].astype(int), stale[470, 630].astype(int)
    assert np.allclose(corner_live, [255, 255, 255], atol=3)
    expected = np.array(VIEW.stale_background_rgba[:3]) * 255
    assert np.allclose(corner_stale, expected, atol=4), corner_stale
    assert _red_centroid(stale_path)[2] > 100, "the last valid state must stay drawn"


def test_no_display_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    scene = MirrorScene("pendulum", room=RoomConfig(show=False))
    with pytest.raises(RendererUnavailableError, match=r"no DISPLAY.*Xvfb.*render:=false"):
        SceneRenderer(scene.system_container, VIEW, fps=60.0).start()
