"""One run's closed loop as the two modes integrate it (:class:`ClosedLoop`).

:func:`rled_control.simulation.run.run_closed_loop` checks the arguments and builds it;
:func:`rled_control.simulation.continuous.run_continuous` and
:func:`rled_control.simulation.sampled.run_sampled` integrate it into its recorder.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rled_control.compiled.loop import CompiledLoop
from rled_control.controllers.base import Controller
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.rled_plant import RLEDPlant
from rled_control.simulation.recorder import Recorder

__all__ = ["ClosedLoop"]


@dataclass(frozen=True)
class ClosedLoop:
    """What one run's integration needs: plant, controller, initial states, settings, output."""

    plant: RLEDPlant
    controller: Controller
    plant_state0: np.ndarray
    controller_state0: np.ndarray
    horizon: float
    settings: SimulationSettings
    recorder: Recorder
    bar: Any
    kernel: CompiledLoop | None = None  # the compiled loop, or None for the Python path
    progress: bool | None = None  # the progress setting, for the recording's bar
    started: float = 0.0  # time.perf_counter() at the run's start, for the recording's bar
