"""The headset view in a real browser: vr_sync (a real process, the web viewer on, no Exudyn
window) mirrors the states this test publishes over Fast DDS; Debian's Chromium, headless,
loads the page vr_sync serves and is read over the DevTools protocol. The page loads and
connects, draws the pendulum's tip where a known state puts it (the desktop camera is vr_sync's
ViewConfig, whose formula the Xvfb test holds against gravity), follows a moving state, and
turns stale when the states stop and when vr_sync goes. Contracts only: every wait is a wait,
not a verdict.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from vr_support.chromium import HeadlessChromium, chromium_executable
from vr_support.processes import private_dir, wait_for_log
from vr_support.state_publisher import StatePublisher

from exucobot_bridge.harness.processes import NodeProcess, start_node
from exucobot_bridge.model import InteractiveModel
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.web.web_viewer_config import DEFAULT_BUNDLE_DIR

pytestmark = pytest.mark.dds

START_S = 300.0
"""How long vr_sync may take to start (Exudyn, rclpy; a shared 2-core machine): a wait."""
EVENT_S = 60.0
"""How long the page may take to show an event."""
VIEW = ViewConfig(window_size_px=(640, 480), zoom_m=0.5)
"""vr_sync's view (the default rotation) in the browser's 640 x 480 viewport."""
TOLERANCE_PX = 20.0  # the tip sphere is 14 px in radius here


@dataclass
class Viewer:
    node: NodeProcess
    publisher: StatePublisher
    browser: HeadlessChromium
    url: str


def _red_centroid(rgb: np.ndarray) -> tuple[float, float, int]:
    r, g, b = (rgb[:, :, i].astype(int) for i in range(3))
    red = (r > 150) & (g < 80) & (b < 80)
    ys, xs = np.nonzero(red)
    if len(xs) == 0:
        return float("nan"), float("nan"), 0
    return float(np.median(xs)), float(np.median(ys)), int(red.sum())


@pytest.fixture(scope="module")
def viewer() -> Iterator[Viewer]:
    if chromium_executable() is None:
        pytest.fail("no chromium: tools/system_packages.txt lists it; run `make setup` as root")
    if not (DEFAULT_BUNDLE_DIR / "index.html").is_file():
        pytest.fail(f"the front end is not built ({DEFAULT_BUNDLE_DIR}); `make setup` builds it")
    with private_dir("web_viewer") as root:
        node = start_node("vr_sync", root, "-p", "render:=false", "-p", "ee_source:=none",
                          "-p", "devices.source:=static", "-p", "web.enable:=true",
                          "-p", "web.port:=0", "-p", f"view.zoom_m:={VIEW.zoom_m}",
                          params_file=None)
        publisher = StatePublisher()
        browser = None
        try:
            wait_for_log(node, "mirroring model", START_S)
            match = re.search(r"web viewer: serving (http://\S+/)", node.log())
            assert match, node.log()[-3000:]
            browser = HeadlessChromium(*VIEW.window_size_px)
            yield Viewer(node, publisher, browser, match.group(1))
        finally:
            if browser is not None:
                browser.close()
            publisher.close()
            node.stop()


@pytest.fixture(scope="module")
def states() -> dict[str, InteractiveModel]:
    hanging = InteractiveModel.load("pendulum")
    hanging.step(10)
    swung = InteractiveModel.load("pendulum")
    swung.set_wrench([40.0, 0.0, 0.0])
    swung.step(400)  # out ~0.33 m along +x, in the view plane
    return {"hanging": hanging, "swung": swung}


def _tip_px(browser: HeadlessChromium) -> tuple[float, float]:
    u, v, n_red = _red_centroid(browser.screenshot())
    assert n_red > 100, "no red tip drawn"
    return u, v


def _show(viewer: Viewer, sim: InteractiveModel) -> None:
    """Publish ``sim``'s state and wait until the page drew a frame of it."""
    first_step = viewer.publisher.hold(sim.system_state())
    viewer.browser.wait_until(f"window.exucobotViewer.state === 'live' && "
                              f"window.exucobotViewer.lastStep >= {first_step}", EVENT_S,
                              f"a drawn frame of step {first_step}")


def test_the_page_loads_connects_and_shows_stale_before_the_first_state(viewer: Viewer) -> None:
    viewer.browser.navigate(viewer.url)
    items = viewer.browser.wait_until("window.exucobotViewer && "
                                      "window.exucobotViewer.sceneItems.length > 0 && "
                                      "window.exucobotViewer.framesReceived > 0 && "
                                      "window.exucobotViewer.sceneItems", EVENT_S,
                                      "the scene and a first frame")
    assert "object 1" in items, items  # the pendulum's body
    page = viewer.browser.evaluate("window.exucobotViewer")
    assert page["state"] == "stale" and "no MbsState yet" in page["statusText"], page
    wait_for_log(viewer.node, "web viewer: client 127.0.0.1:", EVENT_S)


def test_the_tip_is_drawn_where_the_known_state_puts_it(viewer: Viewer, states) -> None:
    for name in ("hanging", "swung"):
        sim = states[name]
        _show(viewer, sim)
        u, v = _tip_px(viewer.browser)
        expected = VIEW.pixel_of(sim.uip_state().position_m)
        assert np.hypot(u - expected[0], v - expected[1]) < TOLERANCE_PX, (
            f"{name}: tip drawn at ({u:.0f}, {v:.0f}) px, the state puts it at "
            f"({expected[0]:.0f}, {expected[1]:.0f}) px")
    hanging_px = VIEW.pixel_of(states["hanging"].uip_state().position_m)
    swung_px = VIEW.pixel_of(states["swung"].uip_state().position_m)
    assert np.hypot(*np.subtract(hanging_px, swung_px)) > 100  # the check can tell them apart


def test_the_page_follows_a_moving_state(viewer: Viewer) -> None:
    sim = InteractiveModel.load("pendulum")
    sim.set_wrench([60.0, 0.0, 0.0])
    drawn_steps = []
    for _ in range(8):  # swinging out: a new state for each of the page's frames
        sim.step(40)
        _show(viewer, sim)
        drawn_steps.append(viewer.browser.evaluate("window.exucobotViewer.lastStep"))
    u, v = _tip_px(viewer.browser)
    expected = VIEW.pixel_of(sim.uip_state().position_m)
    start = VIEW.pixel_of(np.array([0.0, 0.0, -0.5]))
    assert np.hypot(*np.subtract(expected, start)) > 100
    assert np.hypot(u - expected[0], v - expected[1]) < TOLERANCE_PX, (u, v, expected)
    assert drawn_steps == sorted(drawn_steps) and len(set(drawn_steps)) == len(drawn_steps)


def test_the_page_turns_stale_when_the_states_stop_and_live_when_they_return(
        viewer: Viewer, states) -> None:
    _show(viewer, states["swung"])
    viewer.publisher.pause()
    text = viewer.browser.wait_until("window.exucobotViewer.state === 'stale' && "
                                     "window.exucobotViewer.statusText", EVENT_S, "stale")
    assert "no MbsState for" in text, text
    rgb = viewer.browser.screenshot()
    expected = np.array(VIEW.stale_background_rgba[:3]) * 255
    assert np.allclose(rgb[470, 630].astype(int), expected, atol=4), rgb[470, 630]
    assert _red_centroid(rgb)[2] > 100, "the last valid state must stay drawn"
    _show(viewer, states["hanging"])
    assert np.allclose(viewer.browser.screenshot()[470, 630].astype(int), [255, 255, 255],
                       atol=3)


def test_the_page_turns_stale_when_vr_sync_goes(viewer: Viewer, states) -> None:
    _show(viewer, states["hanging"])
    assert viewer.node.stop() == 0, viewer.node.log()[-3000:]
    text = viewer.browser.wait_until("window.exucobotViewer.state === 'stale' && "
                                     "window.exucobotViewer.statusText", EVENT_S, "stale")
    assert "no connection to vr_sync" in text or "no frame from vr_sync" in text, text


def test_the_built_page_loads_no_script_from_another_host() -> None:
    """Nothing is fetched from a CDN at run time: the built page names no remote script."""
    for path in Path(DEFAULT_BUNDLE_DIR).iterdir():
        text = path.read_text(errors="replace")
        assert not re.search(r"<script[^>]+src=\"https?://", text), path
        assert not re.search(r"import\s*\(?\s*[\"']https?://", text), path
