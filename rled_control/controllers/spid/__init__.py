"""SP-ID, Liu & Poignet's law (eqs. 9-15, 36-40), in one package.

* :mod:`~rled_control.controllers.spid.values` — :class:`SPIDGains` (the gain list, declared
  once: :data:`SPID_GAINS`), :class:`SPIDEstimates`, :class:`SPIDBounds`;
* :mod:`~rled_control.controllers.spid.state` — :class:`SPIDState`, :class:`SPIDOutput`, the
  state's layout and unpacking, the estimates' descriptions;
* :mod:`~rled_control.controllers.spid.law` — :class:`SPIDController`, the public face, whose
  methods delegate to :mod:`~rled_control.controllers.spid.step` (the step form, the hot path)
  and :mod:`~rled_control.controllers.spid.batch` (the batch form);
* :mod:`~rled_control.controllers.spid.reference` — the law written plainly, the oracle;
* :mod:`~rled_control.controllers.spid.config` — its scenario section and ``ControllerType``.
"""

from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.controllers.spid.law import SPIDController
from rled_control.controllers.spid.state import SPIDOutput, SPIDState, spid_estimate_info
from rled_control.controllers.spid.values import (
    SPID_GAINS,
    GainSpec,
    SPIDBounds,
    SPIDEstimates,
    SPIDGains,
)

__all__ = [
    "SPID_GAINS",
    "GainSpec",
    "KinematicRegressorLike",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
    "spid_estimate_info",
]
