"""Controllers: a small base protocol and the SP-ID controller of Liu & Poignet."""

from rled_control.controllers.base import Controller, ControllerOutput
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
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
]
