"""Scenario paths, as the sweeps name fields: :mod:`rled_control.scenario.paths`.

The path syntax moved below the scenario package so that :meth:`Scenario.with_values
<rled_control.scenario.Scenario.with_values>` can use it too; this module re-exports it.
"""

from rled_control.scenario.paths import ScenarioPath, ScenarioPathError, set_path

__all__ = ["ScenarioPath", "ScenarioPathError", "set_path"]
