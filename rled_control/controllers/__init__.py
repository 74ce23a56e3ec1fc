"""Controllers: a small base protocol (with its estimate descriptions) and the SP-ID law."""

from rled_control.controllers.base import Controller, ControllerOutput, EstimateInfo
from rled_control.controllers.spid import (
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
    SPIDOutput,
    SPIDState,
)

__all__ = [
    "Controller",
    "ControllerOutput",
    "EstimateInfo",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
]
