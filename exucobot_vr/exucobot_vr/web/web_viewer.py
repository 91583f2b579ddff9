"""WebViewer: the mirror scene served to web pages (the scene once, a frame per tick).

It exports the :class:`~exucobot_vr.scene.mirror_scene.MirrorScene`'s graphics once, runs the
:class:`~exucobot_vr.web.viewer_server.ViewerServer` and turns each frame tick into a frame
message (:class:`~exucobot_vr.web.frame_stream.FrameStream`). vr_sync feeds it; nothing here
reads a clock or ROS.
"""

from __future__ import annotations

import ssl
from typing import Any

import numpy as np
from numpy.typing import NDArray

from exucobot_vr.scene.frame_clock import Frame
from exucobot_vr.scene.mirror_scene import MirrorScene
from exucobot_vr.scene.view_config import ViewConfig
from exucobot_vr.tracking.rigid_transform import RigidTransform
from exucobot_vr.web.frame_stream import FrameStream
from exucobot_vr.web.registration import (
    KNOB_RADIUS_M,
    Registration,
    RegistrationError,
    RegistrationStore,
    register,
)
from exucobot_vr.web.scene_export import export_scene
from exucobot_vr.web.viewer_messages import (
    DevicePoses,
    RegistrationRequest,
    frame_message,
    registration_message,
    scene_message,
)
from exucobot_vr.web.viewer_server import Log, ViewerServer
from exucobot_vr.web.web_viewer_config import WebViewerConfig


class WebViewer:
    """Raises SceneExportError (a malformed graphics item) when the scene cannot be exported,
    RegistrationError when the stored registration file is not one."""

    def __init__(self, config: WebViewerConfig, scene: MirrorScene, view: ViewConfig,
                 info: Log, warning: Log, tls: ssl.SSLContext | None = None) -> None:
        self._config = config
        self._scene = scene
        self._info, self._warning = info, warning
        self._store = RegistrationStore(config.registration_path)
        self.registration: Registration | None = self._store.load()
        self.registrations = 0
        self.refused_registrations = 0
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
        """Send what this frame tick shows to every page (never blocks). Once registered, the
        page's world is the headset's XR space, else the VR frame."""
        if self.server.clients == 0:
            self._frames.observe(frame)
            return
        T_world_vr = (None if self.registration is None
                      else self.registration.T_xr_robotbase @ T_vr_robotbase.inverse())
        content = self._frames.content(frame, self._scene.sim_time_s, self._scene.item_poses(),
                                       T_vr_mbs, T_vr_robotbase, T_world_vr)
        self.server.publish(frame_message(content))

    def handle_requests(self, ee_position_base_m: NDArray[np.float64] | None,
                        T_vr_robotbase: RigidTransform,
                        now_ns: int) -> dict[str, RigidTransform]:
        """Registrations and device poses the pages sent since the last call. A registration
        is computed, stored and answered (or refused with the reason, logged and answered).
        Returns the newest pose of each device in the VR frame (T_vr_device), registered;
        nothing before a registration."""
        devices: dict[str, RigidTransform] = {}
        for client, request in self.server.take_requests():
            if isinstance(request, RegistrationRequest):
                self._register(client, request, ee_position_base_m, now_ns)
            elif isinstance(request, DevicePoses) and self.registration is not None:
                T_vr_xr = T_vr_robotbase @ self.registration.T_xr_robotbase.inverse()
                for name, T_xr_device in request.poses_xr.items():
                    devices[name] = T_vr_xr @ T_xr_device
        return devices

    def _register(self, client: str, request: RegistrationRequest,
                  ee_position_base_m: NDArray[np.float64] | None, now_ns: int) -> None:
        try:
            registration = register(request.controller_xr, ee_position_base_m, now_ns,
                                    self._config.max_registration_distance_m,
                                    0.0 if request.touch == "pinch" else KNOB_RADIUS_M)
        except RegistrationError as exc:
            self.refused_registrations += 1
            self._warning(f"web viewer: registration from {client} refused: {exc}")
            self.server.broadcast(registration_message(False, str(exc)))
            return
        self._store.save(registration)
        self.registration = registration
        self.registrations += 1
        base = np.round(registration.T_xr_robotbase.translation_m, 4).tolist()
        text = (f"robot base at {base} m in the headset's space (from {client}); stored in "
                f"{self._store.path}")
        self._info(f"web viewer: registered: {text}")
        self.server.broadcast(registration_message(True, text))

    def counters(self) -> dict[str, object]:
        return {**self.server.counters(), "scene_bytes": self.scene_bytes,
                "registered": self.registration is not None,
                "registrations": self.registrations,
                "refused_registrations": self.refused_registrations}

    def shown_ns(self) -> list[list[object]]:
        """Each 'shown' report: client, seq, state stamp, draw time, received (ns)."""
        return [[s.client, s.report.seq, s.report.stamp_ns, s.report.shown_unix_ns,
                 s.received_unix_ns] for s in list(self.server.shown)]

    def close(self) -> None:
        self.server.stop()
