"""Scenarios: a validated YAML description of one closed-loop simulation.

The package is split by stage; its modules import one way, each only from those above it.
Below it, :mod:`rled_control.config` holds the value types of a config
(:mod:`~rled_control.config.values`) and the controller registry
(:mod:`~rled_control.config.registry`); each controller's own section lives in its package
(``rled_control/controllers/NAME/config.py``) and the built-ins are registered by
:mod:`rled_control.controllers`. This package holds no controller code:

1. :mod:`~rled_control.scenario.schema` — the sections and :class:`Scenario` (structure,
   types and signs, validated by pydantic; the controller's section by its registered type);
2. :mod:`~rled_control.scenario.loading` — strict YAML, pydantic's errors as
   :class:`~rled_control.errors.ConfigError` naming the path (``controller.gains.K_v[1]``),
   the old top-level SP-ID form, :func:`load_scenario`;
3. :mod:`~rled_control.scenario.resolution` — the checks that need the arm (lengths, names,
   bounds, reach), into a :class:`ResolvedScenario` that builds the plant and the controller;
4. :mod:`~rled_control.scenario.derivation` — :func:`scenario_for`, a scenario for another
   controller by that controller's rule from SP-ID's;
5. :mod:`~rled_control.scenario.running` — :func:`simulate`.

The old module paths ``rled_control.config.values``, ``.registry``, ``.spid``,
``.current_loop``, ``.adaptive_jacobian_cascade``, ``.approximate_jacobian`` and ``.ta_pd``
import the moved modules with a DeprecationWarning (:mod:`rled_control._moved`); the section
classes stay importable from this package.

Paths in a config file are relative to the file's folder; a loaded scenario holds them
absolute, so ``Scenario.from_yaml_text(scenario.to_yaml()) == scenario``.
"""

from rled_control.config.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
    controller_type,
    controller_types,
    register,
    register_controller,
)
from rled_control.controllers.adaptive_jacobian_cascade.config import (
    AdaptiveJacobianCascadeConfig,
)
from rled_control.controllers.approximate_jacobian.config import ApproximateJacobianConfig
from rled_control.controllers.spid.config import (
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    LimitAvoidanceConfig,
    SaturationConfig,
    SPIDConfig,
)
from rled_control.controllers.ta_pd.config import TakegakiArimotoConfig
from rled_control.scenario.derivation import scenario_for
from rled_control.scenario.loading import load_scenario
from rled_control.scenario.resolution import ResolvedScenario
from rled_control.scenario.running import simulate
from rled_control.scenario.schema import (
    ActuatorsConfig,
    IKBranch,
    InitialStateConfig,
    JointLimitsConfig,
    NoiseConfig,
    RobotConfig,
    Scenario,
    SimulationConfig,
)

__all__ = [
    "ActuatorsConfig",
    "AdaptiveJacobianCascadeConfig",
    "ApproximateJacobianConfig",
    "BoundsConfig",
    "ControllerConfig",
    "ControllerInputs",
    "ControllerType",
    "EstimatesConfig",
    "GainsConfig",
    "IKBranch",
    "InitialStateConfig",
    "JointLimitsConfig",
    "LimitAvoidanceConfig",
    "NoiseConfig",
    "ResolvedScenario",
    "RobotConfig",
    "SPIDConfig",
    "SaturationConfig",
    "Scenario",
    "SimulationConfig",
    "TakegakiArimotoConfig",
    "controller_type",
    "controller_types",
    "load_scenario",
    "register",
    "register_controller",
    "scenario_for",
    "simulate",
]
