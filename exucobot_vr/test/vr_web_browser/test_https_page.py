"""The page against a server in this process (the real built page, the pendulum's exported
scene, frames from a ticker): over HTTPS with the generated certificate it streams over WSS
and goes live (a headset on the LAN: WebXR's secure context; Chromium accepts the self-signed
certificate as the user does once on the headset); and when the frames stop while the
connection stays open, the page turns stale by its own timer."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
from vr_support.chromium import HeadlessChromium, chromium_executable

from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.certificate import ensure_certificate, server_context
from exucobot_vr.web.scene_export import export_scene
from exucobot_vr.web.viewer_messages import FrameContent, frame_message, scene_message
from exucobot_vr.web.viewer_server import ViewerServer
from exucobot_vr.web.web_viewer_config import DEFAULT_BUNDLE_DIR, WebViewerConfig

EVENT_S = 60.0


class Ticker:
    """Frames as vr_sync's frame tick sends them, at 30 Hz, until paused or stopped."""

    def __init__(self, server: ViewerServer, scene: MirrorScene) -> None:
        self.running = threading.Event()
        self.running.set()
        self._stop = threading.Event()

        def tick() -> None:
            seq = 0
            while not self._stop.wait(1 / 30):
                if not self.running.is_set():
                    continue
                seq += 1
                server.publish(frame_message(FrameContent(
                    seq=seq, step=seq, stamp_ns=1, sim_time_s=0.0, stale=False,
                    stale_text="", poses=scene.item_poses(), frames={},
                    world_from_mbs=RigidTransform(np.eye(3), np.zeros(3)))))

        self._thread = threading.Thread(target=tick, daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)


def _scene_text(scene: MirrorScene) -> str:
    return scene_message(export_scene(scene.graphics_items()), ViewConfig(), 1.0)


def _require_browser() -> None:
    if chromium_executable() is None or not (DEFAULT_BUNDLE_DIR / "index.html").is_file():
        pytest.fail("chromium or the built page is missing; `make setup` as root installs both")


def test_the_page_served_over_https_streams_over_wss_and_goes_live(tmp_path: Path) -> None:
    _require_browser()
    scene = MirrorScene("pendulum")
    cert, key = ensure_certificate(tmp_path / "tls", "127.0.0.1")
    server = ViewerServer(WebViewerConfig(enable=True, port=0), _scene_text(scene), info=print,
                          warning=print, tls=server_context(cert, key))
    server.start()
    ticker = Ticker(server, scene)
    browser = HeadlessChromium(extra_flags=("--ignore-certificate-errors",))
    try:
        browser.navigate(f"https://127.0.0.1:{server.port}/")
        browser.wait_until("window.exucobotViewer && window.exucobotViewer.state === 'live'",
                           EVENT_S, "live over WSS")
        assert browser.evaluate("location.protocol") == "https:"
        assert "object 1" in browser.evaluate("window.exucobotViewer.sceneItems")
    finally:
        browser.close()
        ticker.stop()
        server.stop()


def test_the_page_turns_stale_when_frames_stop_on_an_open_connection() -> None:
    _require_browser()
    scene = MirrorScene("pendulum")
    server = ViewerServer(WebViewerConfig(enable=True, port=0), _scene_text(scene), info=print,
                          warning=print)
    server.start()
    ticker = Ticker(server, scene)
    browser = HeadlessChromium()
    try:
        browser.navigate(f"http://127.0.0.1:{server.port}/")
        browser.wait_until("window.exucobotViewer && window.exucobotViewer.state === 'live'",
                           EVENT_S, "live")
        ticker.running.clear()  # vr_sync hangs: no frame, the socket stays open
        text = browser.wait_until("window.exucobotViewer.state === 'stale' && "
                                  "window.exucobotViewer.statusText", EVENT_S, "stale")
        assert "no frame from vr_sync for" in text, text
        assert server.clients == 1  # the connection was not what ended
        ticker.running.set()
        browser.wait_until("window.exucobotViewer.state === 'live'", EVENT_S, "live again")
    finally:
        browser.close()
        ticker.stop()
        server.stop()
