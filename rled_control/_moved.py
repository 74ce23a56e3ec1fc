"""The module paths of the flat layout (before 0.2), kept working with a deprecation warning.

``import rled_control.model`` (or ``from rled_control.model import ArmModel``) imports
:mod:`rled_control.arm.model` and warns where the module now lives. The modules that became
packages of the same name (``rled_control.plant``, ``rled_control.simulation``,
``rled_control.controllers.spid``, ...) re-export their public names and need no alias.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

__all__ = ["MOVED_MODULES", "install"]

#: Old dotted path -> the module that now holds its code.
MOVED_MODULES: dict[str, str] = {
    "rled_control.actuators": "rled_control.plant.actuators",
    "rled_control.adaptation": "rled_control.controllers.parts.projection",
    "rled_control.believed": "rled_control.results.believed",
    "rled_control.builder": "rled_control.design.from_arm",
    "rled_control.camera": "rled_control.plant.camera",
    "rled_control.collision": "rled_control.arm.collision",
    "rled_control.comparison": "rled_control.analysis.comparison",
    "rled_control.comparison_figures": "rled_control.analysis.comparison_figures",
    "rled_control.conditions": "rled_control.analysis.conditions",
    "rled_control.controllers.current_loop": "rled_control.controllers.parts.current_loop",
    "rled_control.controllers.parameters": "rled_control.controllers.parts.parameters",
    "rled_control.defaults": "rled_control.design.defaults",
    "rled_control.diagnosis": "rled_control.results.diagnosis",
    "rled_control.early_stop": "rled_control.integration.early_stop",
    "rled_control.flow": "rled_control.design.flow",
    "rled_control.ik": "rled_control.arm.ik",
    "rled_control.inertia": "rled_control.arm.inertia",
    "rled_control.joint_stops": "rled_control.plant.joint_stops",
    "rled_control.limit_avoidance": "rled_control.controllers.parts.limit_avoidance",
    "rled_control.linearization": "rled_control.analysis.linearization",
    "rled_control.model": "rled_control.arm.model",
    "rled_control.plots": "rled_control.results.figures",
    "rled_control.record": "rled_control.results.record",
    "rled_control.record_size": "rled_control.results.record_size",
    "rled_control.result": "rled_control.results.result",
    "rled_control.saturation": "rled_control.controllers.parts.saturation",
    "rled_control.scenario.adaptive_jacobian_cascade": (
        "rled_control.controllers.adaptive_jacobian_cascade.config"
    ),
    "rled_control.scenario.approximate_jacobian": (
        "rled_control.controllers.approximate_jacobian.config"
    ),
    "rled_control.scenario.current_loop": "rled_control.controllers.current_loop_config",
    "rled_control.scenario.registry": "rled_control.config.registry",
    "rled_control.scenario.spid": "rled_control.controllers.spid.config",
    "rled_control.scenario.ta_pd": "rled_control.controllers.ta_pd.config",
    "rled_control.scenario.values": "rled_control.config.values",
    "rled_control.setpoints": "rled_control.simulation.setpoints",
    "rled_control.settings": "rled_control.integration.settings",
    "rled_control.simulation.settings": "rled_control.integration.settings",
    "rled_control.simulation.early_stop": "rled_control.integration.early_stop",
    "rled_control.stability": "rled_control.analysis.stability",
    "rled_control.synthetic": "rled_control.arm.synthetic",
    "rled_control.uncertainty": "rled_control.design.uncertainty",
    "rled_control.urdf": "rled_control.arm.urdf",
}


class _MovedModuleLoader(importlib.abc.Loader):
    """Loads an old path as the module it moved to (the same module object)."""

    def __init__(self, new_name: str) -> None:
        self.new_name = new_name

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} moved to {self.new_name}; import it from there "
            "(the old path will be removed in a later release)",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.new_name)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the new module is already executed."""


class _MovedModuleFinder(importlib.abc.MetaPathFinder):
    """Finds the old flat paths of :data:`MOVED_MODULES`."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        new_name = MOVED_MODULES.get(fullname)
        if new_name is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _MovedModuleLoader(new_name))


def install() -> None:
    """Put the finder on ``sys.meta_path`` once (idempotent)."""
    if not any(isinstance(finder, _MovedModuleFinder) for finder in sys.meta_path):
        sys.meta_path.append(_MovedModuleFinder())
