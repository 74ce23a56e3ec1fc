"""Controllers: a small base class, the SP-ID law, its step 1, and the baselines.

One controller, one package: ``controllers/NAME/`` holds its law (``law.py``: NumPy only, no
YAML, no plant), its scenario section and rules (``config.py``: the section, ``resolve``,
``build``, ``from_spid`` and the :class:`~rled_control.config.registry.ControllerType` that
declares what it supports), and its ``__init__.py``. :data:`BUILT_IN` below is the one list
of the built-in controllers; importing this package registers them, in that order, through
:func:`~rled_control.config.registry.register_controller` — the same call a controller
outside the package makes.

To add a first-class controller NAME (six files):

1. ``controllers/NAME/__init__.py``, ``controllers/NAME/law.py`` (a
   :class:`~rled_control.controllers.base.Controller`, opening with its source's equations)
   and ``controllers/NAME/config.py`` (its ``ControllerType``);
2. one line in :data:`BUILT_IN`;
3. its test, ``tests/test_NAME.py``;
4. its doc entry (a row of the README's controller table, with its rule from SP-ID).

Nothing else names it: ``compare``, ``check``, sweeps, the scenario schema and the tests that
walk every controller read the registry (``compared``, ``stability_result``,
``spid_estimates``, ``reads_true_model``). The compiled kernel is the exception: it runs only
the laws it has a describer for (:mod:`rled_control.compiled.describe`).

* :mod:`~rled_control.controllers.base` — the :class:`Controller` base, its declared optional
  capabilities (:class:`Retargetable`, :class:`BelievesVelocity`) and :class:`EstimateInfo`;
  :mod:`~rled_control.controllers.protocols` — what the laws need of the regressor, the bounds
  and the gains; :mod:`~rled_control.controllers.parts` — saturation, projection, limit
  avoidance, the PI current loop (and its config) and the checks of gains and vectors;
* :mod:`~rled_control.controllers.desired_current` — the paper's step 1, (9)-(15);
* :mod:`~rled_control.controllers.spid` — SP-ID, step 1 and the voltage (36)-(40);
* :mod:`~rled_control.controllers.adaptive_jacobian_cascade` — step 1 with adaptation, then
  the PI loop;
* :mod:`~rled_control.controllers.approximate_jacobian` — step 1 with frozen estimates, then
  the PI loop;
* :mod:`~rled_control.controllers.ta_pd` — the oracle: Takegaki & Arimoto's PD with the exact
  model (it reads the true plant), then the PI loop.
"""

from typing import Any

from rled_control.config.registry import ControllerType, register_controller
from rled_control.controllers.adaptive_jacobian_cascade.config import ADAPTIVE_JACOBIAN_CASCADE
from rled_control.controllers.adaptive_jacobian_cascade.law import (
    AdaptiveJacobianCascade,
    CascadeState,
)
from rled_control.controllers.approximate_jacobian.config import APPROXIMATE_JACOBIAN
from rled_control.controllers.approximate_jacobian.law import ApproximateJacobianController
from rled_control.controllers.base import Controller, ControllerOutput, EstimateInfo
from rled_control.controllers.desired_current.law import DesiredCurrentGains, DesiredCurrentLaw
from rled_control.controllers.parts.current_loop import (
    CascadeOutput,
    CurrentLoopCascade,
    PICurrentLoop,
    spid_equivalent_bandwidth,
)
from rled_control.controllers.spid.config import SPID
from rled_control.controllers.spid.law import (
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
    SPIDOutput,
    SPIDState,
)
from rled_control.controllers.ta_pd.config import TA_PD
from rled_control.controllers.ta_pd.law import (
    TakegakiArimotoGains,
    TakegakiArimotoPD,
    TakegakiArimotoState,
)

#: The built-in controllers, registered in this order when the package is imported (the
#: order of ``rled-control compare``'s table and of :func:`controller_types`).
BUILT_IN: tuple[ControllerType[Any, Any], ...] = (
    SPID,
    ADAPTIVE_JACOBIAN_CASCADE,
    APPROXIMATE_JACOBIAN,
    TA_PD,
)

for _entry in BUILT_IN:
    register_controller(_entry)

__all__ = [
    "BUILT_IN",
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
