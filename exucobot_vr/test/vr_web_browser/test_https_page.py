"""A headset on the LAN gets the page over HTTPS (WebXR's secure context): served with the
generated certificate, the page opens its stream over WSS and goes live. The server runs in
this process with the real built page and the pendulum's exported scene; Chromium is told to
accept the self-signed certificate, as the user does once on the headset."""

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


def test_the_page_served_over_https_streams_over_wss_and_goes_live(tmp_path: Path) -> None:
    if chromium_executable() is None or not (DEFAULT_BUNDLE_DIR / "index.html").is_file():
        pytest.fail("chromium or the built page is missing; `make setup` as root installs both")
    scene = MirrorScene("pendulum")
    text = scene_message(export_scene(scene.graphics_items()), ViewConfig(), 1.0)
    cert, key = ensure_certificate(tmp_path / "tls", "127.0.0.1")
    server = ViewerServer(WebViewerConfig(enable=True, port=0), text, info=print,
                          warning=print, tls=server_context(cert, key))
    server.start()
    stop = threading.Event()

    def frames() -> None:  # a frame tick at 30 Hz, as vr_sync's would send them
        seq = 0
        while not stop.wait(1 / 30):
            seq += 1
            server.publish(frame_message(FrameContent(
                seq=seq, step=seq, stamp_ns=1, sim_time_s=0.0, stale=False, stale_text="",
                poses=scene.item_poses(), frames={},
                world_from_mbs=RigidTransform(np.eye(3), np.zeros(3)))))

    ticker = threading.Thread(target=frames, daemon=True)
    ticker.start()
    browser = HeadlessChromium(extra_flags=("--ignore-certificate-errors",))
    try:
        browser.navigate(f"https://127.0.0.1:{server.port}/")
        browser.wait_until("window.exucobotViewer && window.exucobotViewer.state === 'live'",
                           EVENT_S, "live over WSS")
        assert browser.evaluate("location.protocol") == "https:"
        assert "object 1" in browser.evaluate("window.exucobotViewer.sceneItems")
    finally:
        browser.close()
        stop.set()
        ticker.join(5)
        server.stop()
