"""SceneRenderer: Exudyn's OpenGL renderer (a window; works under Xvfb) for the mirror scene.

Exudyn renders in a thread of its own; :meth:`frame` asks it to redraw the current
visualisation state and runs its idle tasks. The stale indication is the background colour
(``ViewConfig.stale_background_rgba``) and a line of window text.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from exucobot_vr.errors import RendererUnavailableError
from exucobot_vr.scene.view_config import ViewConfig


class SceneRenderer:
    def __init__(self, system_container: Any, view: ViewConfig, fps: float) -> None:
        self._sc = system_container
        self._view = view
        self._stale: bool | None = None
        self._running = False
        vs = system_container.visualizationSettings
        vs.general.autoFitScene = False
        vs.general.graphicsUpdateInterval = 1.0 / fps
        vs.general.rendererStartupTimeout = round(view.startup_timeout_s * 1000.0)  # ms
        vs.general.useGradientBackground = False
        vs.general.backgroundColor = list(view.background_rgba)
        vs.view0.window.renderWindowSize = list(view.window_size_px)
        vs.view0.scene.drawCoordinateSystem = False
        vs.view0.scene.drawWorldBasis = False
        vs.general.limitWindowToScreenSize = False
        vs.loads.show = False  # the framework's user-force load at the UIP is not scenery
        vs.view0.window.lockModelView = True
        vs.openGL.advanced.initialModelRotation = view.rotation_matrix().tolist()
        vs.openGL.advanced.initialCenterPoint = list(view.center_m)
        vs.openGL.advanced.initialZoom = view.zoom_m
        vs.openGL.advanced.initialMaxSceneSize = view.max_scene_size_m
        vs.exportImages.saveImageFormat = "PNG"
        vs.exportImages.saveImageSingleFile = True

    def start(self) -> None:
        """Open the window. Raises RendererUnavailableError when no display can be used."""
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise RendererUnavailableError(
                "no DISPLAY for the Exudyn renderer; run under a desktop session or Xvfb "
                "(e.g. `Xvfb :99 & DISPLAY=:99 vr_sync`), or set render:=false")
        try:
            ok = self._sc.renderer.Start()
        except Exception as exc:
            raise RendererUnavailableError(f"Exudyn renderer failed to start: {exc}") from exc
        if ok is False:
            raise RendererUnavailableError("Exudyn renderer failed to start (no OpenGL window)")
        self._running = True
        self.set_stale(True, "waiting for the first MbsState")

    def set_stale(self, stale: bool, text: str = "") -> None:
        """Switch the stale indication (background colour and window text)."""
        vs = self._sc.visualizationSettings
        if stale != self._stale:
            colour = self._view.stale_background_rgba if stale else self._view.background_rgba
            vs.general.backgroundColor = list(colour)
            self._stale = stale
        vs.general.renderWindowString = f"STALE: {text}" if stale else ""

    def frame(self) -> None:
        """Redraw the current state and let the renderer do its idle tasks."""
        if not self._running:
            return
        self._sc.renderer.DoIdleTasks(waitSeconds=0.0)

    def save_image(self, path: Path, timeout_s: float = 10.0) -> Path:
        """Redraw and save a PNG (Exudyn appends '.png'); waits until the file exists."""
        target = Path(path).with_suffix("")
        written = target.with_suffix(".png")
        written.unlink(missing_ok=True)
        self._sc.visualizationSettings.exportImages.saveImageFileName = str(target)
        self._sc.renderer.RedrawAndSaveImage()
        deadline = time.monotonic() + timeout_s
        while not written.is_file() and time.monotonic() < deadline:
            time.sleep(0.02)
        if not written.is_file():
            raise RendererUnavailableError(f"the renderer wrote no image {written}")
        return written

    def stop(self) -> None:
        if self._running:
            self._sc.renderer.Stop()
            self._running = False
