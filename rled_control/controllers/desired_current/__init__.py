"""The desired-current family: a task-space law for I_d and the paper's step 2."""

from rled_control.controllers.desired_current.law import (
    DesiredCurrent,
    DesiredCurrentBatch,
    DesiredCurrentGains,
    DesiredCurrentLaw,
    StepOneSlices,
    step_one_estimate_info,
)

__all__ = [
    "DesiredCurrent",
    "DesiredCurrentBatch",
    "DesiredCurrentGains",
    "DesiredCurrentLaw",
    "StepOneSlices",
    "step_one_estimate_info",
]
