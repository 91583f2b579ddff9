"""Effort pipeline core: measured robot wrench -> filtered user wrench in the base frame."""

from exucobot_bridge.effort.calibration import (
    CalibrationIncompleteError,
    CalibrationResult,
    WrenchCalibration,
)
from exucobot_bridge.effort.effort_config import EffortFilterConfig
from exucobot_bridge.effort.effort_filter import (
    EffortFilter,
    FilteredWrench,
    FilterState,
    RejectReason,
    SampleResult,
)
from exucobot_bridge.effort.low_pass import FirstOrderLowPass
from exucobot_bridge.effort.soft_deadband import clamp_norm, soft_deadband

__all__ = [
    "CalibrationIncompleteError",
    "CalibrationResult",
    "EffortFilter",
    "EffortFilterConfig",
    "FilterState",
    "FilteredWrench",
    "FirstOrderLowPass",
    "RejectReason",
    "SampleResult",
    "WrenchCalibration",
    "clamp_norm",
    "soft_deadband",
]
