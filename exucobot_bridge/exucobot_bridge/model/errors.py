"""Errors of the model interface; each message names the model module concerned."""

from __future__ import annotations

from exucobot_bridge.errors import ExucobotBridgeError


class ModelLoadError(ExucobotBridgeError):
    """The model module could not be found or imported, or has no ``build`` function."""


class ModelBuildError(ExucobotBridgeError):
    """The model's ``build`` raised, returned something other than a valid ModelBuild, or the
    assembled system is unusable (e.g. an unsupported UIP marker)."""


class ModelStateError(ExucobotBridgeError):
    """An operation does not fit the model's role (e.g. stepping a mirror, or a wrong state)."""


class SolverError(ExucobotBridgeError):
    """Exudyn's time integration failed (no Newton convergence, or an exception inside it)."""


class WrenchError(ExucobotBridgeError, ValueError):
    """A force given to the model has the wrong shape or a non-finite component."""
