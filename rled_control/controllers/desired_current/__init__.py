"""The paper's step 1, (9)-(15): the desired current I_d, shared by SP-ID and the cascades.

* :mod:`~rled_control.controllers.desired_current.values` — its gains, outputs, state layout
  and estimates' descriptions;
* :mod:`~rled_control.controllers.desired_current.law` — :class:`DesiredCurrentLaw` (step and
  batch forms);
* :mod:`~rled_control.controllers.desired_current.reference` — the law written plainly, the
  oracle of both forms.
"""

from rled_control.controllers.desired_current.law import DesiredCurrentLaw
from rled_control.controllers.desired_current.values import (
    DesiredCurrent,
    DesiredCurrentBatch,
    DesiredCurrentGains,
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
