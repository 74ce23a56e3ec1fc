"""Controllers: a small base protocol, the SP-ID law, its step 1, and the baselines.

* :mod:`~rled_control.controllers.base` — the :class:`Controller` protocol and
  :class:`EstimateInfo`; :mod:`~rled_control.controllers.protocols` — what the laws need of
  the regressor, the bounds and the gains; :mod:`~rled_control.controllers.parts.parameters` — the
  checks of gains and vectors;
* :mod:`~rled_control.controllers.desired_current.law` — the paper's step 1, (9)-(15);
* :mod:`~rled_control.controllers.spid.law` — SP-ID, step 1 and the voltage (36)-(40);
* :mod:`~rled_control.controllers.parts.current_loop` — the PI current loop of the baselines;
* :mod:`~rled_control.controllers.adaptive_jacobian_cascade.law` — step 1 with adaptation, then
  the PI loop;
* :mod:`~rled_control.controllers.approximate_jacobian.law` — step 1 with frozen estimates, then
  the PI loop;
* :mod:`~rled_control.controllers.ta_pd.law` — the oracle: Takegaki & Arimoto's PD with the exact
  model (it reads the true plant), then the PI loop.
"""

from rled_control.controllers.adaptive_jacobian_cascade.law import (
    AdaptiveJacobianCascade,
    CascadeState,
)
from rled_control.controllers.approximate_jacobian.law import ApproximateJacobianController
from rled_control.controllers.base import Controller, ControllerOutput, EstimateInfo
from rled_control.controllers.desired_current.law import DesiredCurrentGains, DesiredCurrentLaw
from rled_control.controllers.parts.current_loop import (
    CascadeOutput,
    CurrentLoopCascade,
    PICurrentLoop,
    spid_equivalent_bandwidth,
)
from rled_control.controllers.spid.law import (
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
    SPIDOutput,
    SPIDState,
)
from rled_control.controllers.ta_pd.law import (
    TakegakiArimotoGains,
    TakegakiArimotoPD,
    TakegakiArimotoState,
)

__all__ = [
    "AdaptiveJacobianCascade",
    "ApproximateJacobianController",
    "CascadeOutput",
    "CascadeState",
    "Controller",
    "ControllerOutput",
    "CurrentLoopCascade",
    "DesiredCurrentGains",
    "DesiredCurrentLaw",
    "EstimateInfo",
    "PICurrentLoop",
    "SPIDBounds",
    "SPIDController",
    "SPIDEstimates",
    "SPIDGains",
    "SPIDOutput",
    "SPIDState",
    "TakegakiArimotoGains",
    "TakegakiArimotoPD",
    "TakegakiArimotoState",
    "spid_equivalent_bandwidth",
]
