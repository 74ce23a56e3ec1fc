"""The paper's step 1, (9)-(15): the desired current I_d, shared by SP-ID and the cascades.

* :mod:`~rled_control.controllers.desired_current.values` — its gains, outputs, state layout
  and estimates' descriptions;
* :mod:`~rled_control.controllers.desired_current.law` — :class:`DesiredCurrentLaw`, the public
  face (its construction and values), whose methods delegate to
  :mod:`~rled_control.controllers.desired_current.step` (the step form, the hot path),
  :mod:`~rled_control.controllers.desired_current.batch` (the batch form) and
  :mod:`~rled_control.controllers.desired_current.bounds` (the projection bounds applied to
  θ̂_J, θ̂_K);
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
