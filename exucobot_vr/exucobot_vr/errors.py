"""Root error type of exucobot_vr; the core packages define specific subclasses next to it."""

from __future__ import annotations

from exucobot_bridge.errors import ConfigError


class ExucobotVrError(Exception):
    """Base class of every error raised by exucobot_vr."""


class VrConfigError(ExucobotVrError, ConfigError):
    """A VR configuration value is invalid; the message names the parameter and why.

    Also a ``ConfigError`` (a ``ValueError``), so ``run_node`` reports it as
    ``refusing to start: ...``.
    """


class StartupError(ExucobotVrError, ValueError):
    """vr_sync cannot start (model, device source or renderer unusable); a ``ValueError`` so
    ``run_node`` reports ``refusing to start: ...`` with the reason and exits 2."""


class StateMismatchError(ExucobotVrError):
    """A received MbsState does not fit the locally built model (different model file or
    parameters on the two machines); the message lists the differing array sizes."""


class DeviceUnavailableError(ExucobotVrError):
    """A tracking-device source cannot be used (no OpenVR runtime, no headset, unreadable
    replay file); the message says why and which fallback to choose."""


class DeviceNotFoundError(ExucobotVrError):
    """A device configured by serial number is not among the devices the source reports."""


class RendererUnavailableError(ExucobotVrError):
    """The Exudyn renderer could not open a window (no DISPLAY, no OpenGL)."""
