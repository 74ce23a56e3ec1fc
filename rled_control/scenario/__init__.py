"""Scenarios: a validated YAML description of one closed-loop simulation.

The package is split by stage; its modules import one way, each only from those above it:

1. :mod:`~rled_control.scenario.values` — the value types of a config (numbers, per-joint
   vectors, parameter vectors, paths) and the base of every section;
2. :mod:`~rled_control.scenario.registry` — the controllers a scenario can name
   (``controller: {type: NAME, ...}``): each one's section, resolution and construction;
3. :mod:`~rled_control.scenario.schema` — the sections and :class:`Scenario` (structure,
   types and signs, validated by pydantic; the controller's section by its registered type);
4. :mod:`~rled_control.scenario.loading` — strict YAML, pydantic's errors as
   :class:`~rled_control.errors.ConfigError` naming the path (``controller.gains.K_v[1]``),
   the old top-level SP-ID form, :func:`load_scenario`;
5. :mod:`~rled_control.scenario.resolution` — the checks that need the arm (lengths, names,
   bounds, reach), into a :class:`ResolvedScenario` that builds the plant and the controller;
6. the controllers' scenario modules, which register themselves when imported:
   :mod:`~rled_control.scenario.spid` (``type: spid``, the default), the baselines' PI loop
   :mod:`~rled_control.scenario.current_loop`,
   :mod:`~rled_control.scenario.adaptive_jacobian_cascade`,
   :mod:`~rled_control.scenario.approximate_jacobian` and :mod:`~rled_control.scenario.ta_pd`
   (the oracle, the one type that reads the true model);
7. :mod:`~rled_control.scenario.derivation` — :func:`scenario_for`, a scenario for another
   controller by that controller's rule from SP-ID's;
8. :mod:`~rled_control.scenario.running` — :func:`simulate`.

Paths in a config file are relative to the file's folder; a loaded scenario holds them
absolute, so ``Scenario.from_yaml_text(scenario.to_yaml()) == scenario``.
"""

from rled_control.scenario.loading import load_scenario
from rled_control.scenario.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
    controller_type,
    controller_types,
    register,
)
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

# The built-in controllers register themselves when imported (one import per controller
# module); the package imports them all, so the registry is complete before any validation.
from rled_control.scenario.spid import (  # isort: split
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    LimitAvoidanceConfig,
    SaturationConfig,
    SPIDConfig,
)

from rled_control.scenario.adaptive_jacobian_cascade import (  # isort: split
    AdaptiveJacobianCascadeConfig,
)

from rled_control.scenario.approximate_jacobian import ApproximateJacobianConfig
from rled_control.scenario.derivation import scenario_for
from rled_control.scenario.ta_pd import TakegakiArimotoConfig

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
    "scenario_for",
    "simulate",
]
