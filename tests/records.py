"""Run records for hand-made results (results the tests build without simulating).

A :class:`~rled_control.results.result.SimulationResult` carries the :class:`RunRecord` of its run;
:func:`run_record` writes one for an arm the way :func:`rled_control.run_closed_loop` would,
with the estimates a test chooses to describe.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.controllers.base import EstimateInfo
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.actuators import Actuators
from rled_control.results.record import ArmRecord, ControllerRecord, RunRecord, ScenarioRecord


def run_record(
    arm: ArmModel,
    *,
    target: Sequence[float],
    horizon: float,
    estimates: Sequence[EstimateInfo] = (),
    parameter_names: Sequence[str] = (),
    actuators: Actuators | None = None,
    kinematic_parameters: Mapping[str, float] | None = None,
    name: str | None = None,
) -> RunRecord:
    """The record of a run of ``arm`` whose controller keeps ``estimates``.

    ``kinematic_parameters`` (the true θ_J) or ``name`` make it a run from a scenario.
    """
    zeros = (0.0,) * arm.n
    scenario = None
    if kinematic_parameters is not None or name is not None:
        scenario = ScenarioRecord(
            name=name, yaml="", kinematic_parameters=dict(kinematic_parameters or {})
        )
    return RunRecord(
        arm=ArmRecord.of(arm),
        actuators=actuators if actuators is not None else Actuators.uniform(arm.n, 1, 1, 1, 1),
        damping=tuple(tuple(row) for row in np.eye(arm.n).tolist()),
        controller=ControllerRecord(
            type="synthetic",
            settings={},
            estimates=tuple(estimates),
            parameter_names=tuple(parameter_names),
        ),
        simulation=SimulationSettings(),
        target=tuple(float(x) for x in target),
        q0=zeros,
        qd0=zeros,
        I0=zeros,
        horizon=float(horizon),
        scenario=scenario,
    )
