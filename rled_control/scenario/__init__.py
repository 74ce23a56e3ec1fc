"""Scenarios: a validated YAML description of one closed-loop simulation.

The package is split by stage; its modules import one way, each only from those above it:

1. :mod:`~rled_control.scenario.values` — the value types of a config (numbers, per-joint
   vectors, parameter vectors, paths) and the base of every section;
2. :mod:`~rled_control.scenario.schema` — the sections and :class:`Scenario` (structure,
   types and signs, validated by pydantic);
3. :mod:`~rled_control.scenario.loading` — strict YAML, pydantic's errors as
   :class:`~rled_control.errors.ConfigError` naming the path (``gains.K_v[1]``),
   :func:`load_scenario`;
4. :mod:`~rled_control.scenario.resolution` — the checks that need the arm (lengths, names,
   bounds, reach), into a :class:`ResolvedScenario` that builds the plant and controller;
5. :mod:`~rled_control.scenario.running` — :func:`simulate`.

Paths in a config file are relative to the file's folder; a loaded scenario holds them
absolute, so ``Scenario.from_yaml_text(scenario.to_yaml()) == scenario``.
"""

from rled_control.scenario.loading import load_scenario
from rled_control.scenario.resolution import ResolvedScenario
from rled_control.scenario.running import simulate
from rled_control.scenario.schema import (
    ActuatorsConfig,
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    IKBranch,
    InitialStateConfig,
    NoiseConfig,
    RobotConfig,
    SaturationConfig,
    Scenario,
    SimulationConfig,
)

__all__ = [
    "ActuatorsConfig",
    "BoundsConfig",
    "EstimatesConfig",
    "GainsConfig",
    "IKBranch",
    "InitialStateConfig",
    "NoiseConfig",
    "ResolvedScenario",
    "RobotConfig",
    "SaturationConfig",
    "Scenario",
    "SimulationConfig",
    "load_scenario",
    "simulate",
]
