"""Programming interface for Exudyn models driven through the robot (thesis RobotVrInterface).

A user model is a module with ``build(mbs, params) -> ModelBuild``; :class:`InteractiveModel`
loads it, adds the force at the UIP, the pre-step hook and the step-wise solver, and exposes
the UIP motion and the system state. ``simulation.RealtimePacer`` keeps it in real
time.

`InteractiveModel` (Exudyn) is imported on first use: the nodes that only read model states
(the bridge, the recorder) then start without importing Exudyn.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from exucobot_bridge.model.errors import (
    ModelBuildError,
    ModelLoadError,
    ModelStateError,
    SolverError,
    WrenchError,
)
from exucobot_bridge.model.model_build import ModelBuild, PreStepHook
from exucobot_bridge.model.model_config import AXIS_NAMES, ModelConfig
from exucobot_bridge.model.model_loader import bundled_model_names, load_model_module
from exucobot_bridge.model.model_state import SystemStateArrays, UipState

if TYPE_CHECKING:
    from exucobot_bridge.model.interactive_model import InteractiveModel

__all__ = [
    "AXIS_NAMES",
    "InteractiveModel",
    "ModelBuild",
    "ModelBuildError",
    "ModelConfig",
    "ModelLoadError",
    "ModelStateError",
    "PreStepHook",
    "SolverError",
    "SystemStateArrays",
    "UipState",
    "WrenchError",
    "bundled_model_names",
    "load_model_module",
]


def __getattr__(name: str) -> Any:
    if name == "InteractiveModel":
        from exucobot_bridge.model.interactive_model import InteractiveModel
        return InteractiveModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
