"""WebViewer: the mirror scene served to web pages (the scene once, a frame per tick).

It exports the :class:`~exucobot_vr.scene.mirror_scene.MirrorScene`'s graphics once, runs the
:class:`~exucobot_vr.web.viewer_server.ViewerServer` and turns each frame tick into a frame
message (:class:`~exucobot_vr.web.frame_stream.FrameStream`). vr_sync feeds it; nothing here
reads a clock or ROS.
"""

from __future__ import annotations

import ssl
from typing import Any

from exucobot_vr.scene.frame_clock import Frame
from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.frame_stream import FrameStream
from exucobot_vr.web.scene_export import export_scene
from exucobot_vr.web.viewer_messages import frame_message, scene_message
from exucobot_vr.web.viewer_server import Log, ViewerServer
from exucobot_vr.web.web_viewer_config import WebViewerConfig


class WebViewer:
    """Raises SceneExportError (a malformed graphics item) when the scene cannot be exported."""

    def __init__(self, config: WebViewerConfig, scene: MirrorScene, view: ViewConfig,
                 info: Log, warning: Log, tls: ssl.SSLContext | None = None) -> None:
        self._config = config
        self._scene = scene
        exported = export_scene(scene.graphics_items())
        self.description = (f"{len(exported.items)} items, {exported.triangles} triangles"
                            + (f", not drawn: {dict(exported.skipped)}" if exported.skipped
                               else ""))
        self.scene_bytes = 0
        text = scene_message(exported, view, config.page_stale_after_s)
        self.scene_bytes = len(text)
        self.server = ViewerServer(config, text, info, warning, tls)
        self._frames = FrameStream()

    def start(self) -> int:
        """Serve; returns the port. Raises WebViewerError."""
        return self.server.start()

    @property
    def url(self) -> str:
        scheme = "http" if self.server.tls is None else "https"
        host = self._config.host
        host = f"[{host}]" if ":" in host else host
        return f"{scheme}://{host}:{self.server.port}/"

    def frame(self, frame: Frame[Any], T_vr_mbs: RigidTransform | None,
              T_vr_robotbase: RigidTransform) -> None:
        """Send what this frame tick shows to every page (never blocks)."""
        if self.server.clients == 0:
            self._frames.observe(frame)
            return
        content = self._frames.content(frame, self._scene.sim_time_s, self._scene.item_poses(),
                                       T_vr_mbs, T_vr_robotbase)
        self.server.publish(frame_message(content))

    def counters(self) -> dict[str, object]:
        return {**self.server.counters(), "scene_bytes": self.scene_bytes}

    def shown_ns(self) -> list[list[object]]:
        """Each 'shown' report: client, seq, state stamp, draw time, received (ns)."""
        return [[s.client, s.report.seq, s.report.stamp_ns, s.report.shown_unix_ns,
                 s.received_unix_ns] for s in list(self.server.shown)]

    def close(self) -> None:
        self.server.stop()
