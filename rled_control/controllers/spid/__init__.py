"""SP-ID, Liu & Poignet's law (eqs. 9-15, 36-40): the law and its values."""

from rled_control.controllers.spid.law import (
    KinematicRegressorLike,
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
    SPIDOutput,
    SPIDState,
    spid_estimate_info,
)

__all__ = [
    "KinematicRegressorLike",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
    "spid_estimate_info",
]
