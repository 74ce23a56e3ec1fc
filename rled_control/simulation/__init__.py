"""The closed loop in time: the run and set-point sequences.

Modules: :mod:`~rled_control.simulation.run` (:func:`run_closed_loop`, the entry point), the
two modes :mod:`~rled_control.simulation.continuous` and
:mod:`~rled_control.simulation.sampled`, what they integrate
(:mod:`~rled_control.simulation.closed_loop`) and record into
(:mod:`~rled_control.simulation.recorder`), and :mod:`~rled_control.simulation.setpoints` (a
sequence of targets). What a run is configured with and when it stops is
:mod:`rled_control.integration`, below this package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rled_control.simulation.run import (
        MODES,
        SOLVERS,
        MeasurementNoise,
        SimulationSettings,
        record_size,
        run_closed_loop,
    )

__all__ = [
    "MODES",
    "MeasurementNoise",
    "SOLVERS",
    "SimulationSettings",
    "record_size",
    "run_closed_loop",
]


def __getattr__(name: str) -> Any:
    """Import :mod:`rled_control.simulation.run` on first use of one of its names.

    The package is imported by modules below :mod:`rled_control.simulation.run` (for their own
    submodules), so an eager import here would be circular.
    """
    if name in __all__:
        return getattr(importlib.import_module("rled_control.simulation.run"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
