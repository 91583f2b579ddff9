"""Root error type of exucobot_bridge; modules define specific subclasses next to their code."""

from __future__ import annotations


class ExucobotBridgeError(Exception):
    """Base class of every error raised by exucobot_bridge."""


class ConfigError(ExucobotBridgeError, ValueError):
    """A configuration value is invalid; the message names the parameter and the valid range."""
