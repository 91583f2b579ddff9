"""ViewConfig: the desktop (companion) window's camera and the stale indication colours."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exucobot_bridge.errors import ConfigError
from exucobot_bridge.frames.rotation import as_rotation_matrix
from exucobot_vr.errors import VrConfigError


@dataclass(frozen=True)
class ViewConfig:
    """Orthographic Exudyn view of the scene (MBS frame).

    Exudyn's convention (checked by the render test): a scene point p appears at screen
    coordinates ``q = rotation^T @ p - center``; screen x right, y up, z towards the viewer; the
    window shows ``|q_y| <= zoom`` (m) over its height.
    """

    window_size_px: tuple[int, int] = (1024, 768)
    rotation: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0)
    """Row-major 3x3; default: looking along +y of the MBS frame, MBS x right and MBS z
    (against gravity) up: screen (x, y, z) = MBS (x, z, -y)."""
    center_m: tuple[float, float, float] = (0.0, -0.25, 0.0)
    """Screen-frame point at the window centre (Exudyn's initialCenterPoint), m; default: half
    way down a 0.5 m pendulum hanging from the MBS origin."""
    zoom_m: float = 1.0
    """Half the visible height, m."""
    max_scene_size_m: float = 20.0
    """Depth range for clipping (room scale), m."""
    background_rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    stale_background_rgba: tuple[float, float, float, float] = (0.55, 0.55, 0.9, 1.0)
    """Background while no valid state arrives (the last valid state stays drawn)."""
    startup_timeout_s: float = 30.0
    """How long the renderer may take to open its window, s, before vr_sync refuses to start
    (Exudyn's own 2.5 s is too short for software GL on a busy machine)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "window_size_px", tuple(int(v) for v in self.window_size_px))
        if len(self.window_size_px) != 2 or min(self.window_size_px) < 16:
            raise VrConfigError(f"view.window_size_px={list(self.window_size_px)} must be two "
                                "sizes >= 16 px")
        if len(self.rotation) != 9:
            raise VrConfigError("view.rotation must be 9 numbers (3x3 row-major)")
        try:
            as_rotation_matrix(np.reshape(self.rotation, (3, 3)), "view.rotation")
        except ConfigError as exc:
            raise VrConfigError(str(exc)) from exc
        if not np.isfinite(self.zoom_m) or self.zoom_m <= 0.0:
            raise VrConfigError(f"view.zoom_m={self.zoom_m!r} must be > 0")
        if not np.isfinite(self.startup_timeout_s) or self.startup_timeout_s <= 0.0:
            raise VrConfigError(f"view.startup_timeout_s={self.startup_timeout_s!r} must be > 0 s")
        for name in ("background_rgba", "stale_background_rgba"):
            rgba = getattr(self, name)
            if len(rgba) != 4 or not all(0.0 <= c <= 1.0 for c in rgba):
                raise VrConfigError(f"view.{name}={list(rgba)} must be 4 numbers in [0, 1]")

    def rotation_matrix(self) -> np.ndarray:
        return np.reshape(np.asarray(self.rotation, dtype=float), (3, 3))

    def pixel_of(self, point_scene_m: np.ndarray) -> tuple[float, float]:
        """Where Exudyn draws a scene point in the window (u right, v down, px)."""
        width, height = self.window_size_px
        q = self.rotation_matrix().T @ np.asarray(point_scene_m, dtype=float) - np.asarray(
            self.center_m, dtype=float)
        scale = height / (2.0 * self.zoom_m)
        return width / 2.0 + q[0] * scale, height / 2.0 - q[1] * scale
