"""The truth the controller may not read: the RLED plant, its motors, joint stops and camera.

Modules: :mod:`~rled_control.plant.rled_plant` (the paper's model (4)-(5)),
:mod:`~rled_control.plant.actuators` (DC motors), :mod:`~rled_control.plant.joint_stops`
(the URDF's limits as hard stops), :mod:`~rled_control.plant.camera` (a late, noisy X).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rled_control.plant.rled_plant import (
        Measurement,
        PlantState,
        RLEDPlant,
    )

__all__ = [
    "Measurement",
    "PlantState",
    "RLEDPlant",
]


def __getattr__(name: str) -> Any:
    """Import :mod:`rled_control.plant.rled_plant` on first use of one of its names.

    The package is imported by modules below :mod:`rled_control.plant.rled_plant` (for their own
    submodules), so an eager import here would be circular.
    """
    if name in __all__:
        return getattr(importlib.import_module("rled_control.plant.rled_plant"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
