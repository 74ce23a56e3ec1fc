"""The typed record of what a closed-loop run simulated: :class:`RunRecord`.

:func:`rled_control.simulation.run.run_closed_loop` writes one record per run (the only place
that writes it); the result (:class:`rled_control.results.result.SimulationResult`) carries it, its
file stores it as JSON, and the summary, the figures, the viewer and the ``run`` command read
it by attribute. It holds:

* :class:`ArmRecord` — the arm, enough to rebuild it: :meth:`ArmRecord.load` is the one way
  back from a result to its :class:`~rled_control.arm.model.ArmModel`;
* the true motors (:class:`~rled_control.plant.actuators.Actuators`) and damping B;
* :class:`ControllerRecord` — the controller's type, settings and its estimates'
  descriptions (:class:`~rled_control.controllers.base.EstimateInfo`);
* the :class:`~rled_control.integration.settings.SimulationSettings` (with the camera, if any), the
  target, q(0), the controller's initial state when it was not its own, and the horizon;
* :class:`ScenarioRecord` — when the run came from a scenario: its name, its complete YAML
  (``rled-control run`` on it repeats the run), the example-robot-data name and the true
  kinematic parameters θ_J of the URDF;
* :class:`BackendRecord` — which code computed the run (the compiled kernel or the Python
  path) and why.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.base import EstimateInfo
from rled_control.errors import InvalidParameterError
from rled_control.integration.settings import SimulationSettings
from rled_control.plant.actuators import Actuators
from rled_control.plant.joint_stops import JointStops

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.controllers.base import Controller
    from rled_control.plant.rled_plant import RLEDPlant

__all__ = ["ArmRecord", "BackendRecord", "ControllerRecord", "RunRecord", "ScenarioRecord"]


def _floats(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(values, dtype=float).reshape(-1))


@dataclass(frozen=True)
class ArmRecord:
    """The arm of a run: where its URDF is and how the chain was cut from it.

    Attributes:
        urdf_path: the URDF file (absolute).
        robot_name: the URDF's ``<robot name>``.
        tip: the tip frame.
        task_axes: the task axes, e.g. ``"xy"``.
        gravity: gravity in the base frame. [m/s²]
        package_dirs: folders searched for ``package://`` meshes.
        locked_joints: every locked 1-DOF joint and its value. [rad or m]
        joint_names: the moving joints, base to tip.
        lower_limits: lower joint limits, ``-inf`` where none. [rad or m]
        upper_limits: upper joint limits, ``+inf`` where none. [rad or m]
        velocity_limits: the URDF's joint velocity limits, ``+inf`` where none.
            [rad/s or m/s]
    """

    urdf_path: str
    robot_name: str
    tip: str
    task_axes: str
    gravity: tuple[float, ...]
    package_dirs: tuple[str, ...]
    locked_joints: Mapping[str, float]
    joint_names: tuple[str, ...]
    lower_limits: tuple[float, ...]
    upper_limits: tuple[float, ...]
    velocity_limits: tuple[float, ...] = ()

    @classmethod
    def of(cls, arm: ArmModel) -> ArmRecord:
        """The record of ``arm``."""
        return cls(
            urdf_path=str(Path(arm.urdf_path).resolve()),
            robot_name=str(arm.urdf.robot_name),
            tip=str(arm.tip),
            task_axes=str(arm.task_axes),
            gravity=_floats(arm.gravity),
            package_dirs=tuple(str(p) for p in arm.package_dirs),
            locked_joints={str(k): float(v) for k, v in arm.locked_joints.items()},
            joint_names=tuple(arm.joint_names),
            lower_limits=_floats(arm.lower_limits),
            upper_limits=_floats(arm.upper_limits),
            velocity_limits=_floats(arm.velocity_limits),
        )

    def load(self) -> ArmModel:
        """Rebuild the arm from its URDF (the one way back from a record to the arm).

        Raises:
            UrdfNotFoundError: the URDF recorded here is gone (pass the arm explicitly
                where a function takes one).
        """
        from rled_control.arm.model import ArmModel

        return ArmModel.from_urdf(
            self.urdf_path,
            tip=self.tip,
            task_axes=self.task_axes,
            gravity=self.gravity,
            package_dirs=list(self.package_dirs) or None,
            locked_joints=dict(self.locked_joints),
        )

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary (``±inf`` limits become JSON's ``±Infinity``)."""
        return {
            "urdf_path": self.urdf_path,
            "robot_name": self.robot_name,
            "tip": self.tip,
            "task_axes": self.task_axes,
            "gravity": list(self.gravity),
            "package_dirs": list(self.package_dirs),
            "locked_joints": dict(self.locked_joints),
            "joint_names": list(self.joint_names),
            "lower_limits": list(self.lower_limits),
            "upper_limits": list(self.upper_limits),
            "velocity_limits": list(self.velocity_limits),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ArmRecord:
        """The record written by :meth:`to_json`."""
        return cls(
            urdf_path=str(data["urdf_path"]),
            robot_name=str(data["robot_name"]),
            tip=str(data["tip"]),
            task_axes=str(data["task_axes"]),
            gravity=_floats(data["gravity"]),
            package_dirs=tuple(str(p) for p in data["package_dirs"]),
            locked_joints={str(k): float(v) for k, v in data["locked_joints"].items()},
            joint_names=tuple(str(name) for name in data["joint_names"]),
            lower_limits=_floats(data["lower_limits"]),
            upper_limits=_floats(data["upper_limits"]),
            velocity_limits=_floats(data.get("velocity_limits", ())),
        )


@dataclass(frozen=True)
class ControllerRecord:
    """The controller of a run.

    Attributes:
        type: its :attr:`~rled_control.controllers.base.Controller.name` (``"spid"``), or
            its class name.
        settings: its :meth:`~rled_control.controllers.base.Controller.settings`
            (JSON-able: gains, initial estimates, bounds, ...).
        estimates: the descriptions of the estimates the run recorded.
        parameter_names: the kinematic parameters its θ̂_J-like estimates have one entry
            per (the regressor's names; empty when it has none).
    """

    type: str
    settings: Mapping[str, Any]
    estimates: tuple[EstimateInfo, ...]
    parameter_names: tuple[str, ...] = ()

    def estimate(self, name: str) -> EstimateInfo:
        """The description of estimate ``name``.

        Raises:
            KeyError: no estimate of that name (the message lists the controller's).
        """
        for info in self.estimates:
            if info.name == name:
                return info
        raise KeyError(
            f"controller {self.type!r} has no estimate {name!r}; its estimates: "
            f"{[info.name for info in self.estimates]}"
        )

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary."""
        return {
            "type": self.type,
            "settings": dict(self.settings),
            "estimates": [info.to_json() for info in self.estimates],
            "parameter_names": list(self.parameter_names),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ControllerRecord:
        """The record written by :meth:`to_json`."""
        return cls(
            type=str(data["type"]),
            settings=dict(data["settings"]),
            estimates=tuple(EstimateInfo.from_json(info) for info in data["estimates"]),
            parameter_names=tuple(str(name) for name in data["parameter_names"]),
        )


@dataclass(frozen=True)
class ScenarioRecord:
    """What a run knows when it came from a scenario (:func:`rled_control.simulate`).

    Attributes:
        name: the scenario's name, or ``None``.
        yaml: the complete scenario as YAML; ``rled-control run`` on it repeats the run.
        example_robot_data: the robot's example-robot-data name, when the scenario names one.
        kinematic_parameters: the true θ_J of the URDF (the regressor's nominal values), by
            parameter name. [m]
    """

    name: str | None
    yaml: str
    example_robot_data: str | None = None
    kinematic_parameters: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary."""
        return {
            "name": self.name,
            "yaml": self.yaml,
            "example_robot_data": self.example_robot_data,
            "kinematic_parameters": dict(self.kinematic_parameters),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> ScenarioRecord:
        """The record written by :meth:`to_json`."""
        return cls(
            name=data["name"],
            yaml=str(data["yaml"]),
            example_robot_data=data["example_robot_data"],
            kinematic_parameters={
                str(k): float(v) for k, v in data["kinematic_parameters"].items()
            },
        )


@dataclass(frozen=True)
class BackendRecord:
    """Which code computed the run, and why (:mod:`rled_control.compiled.selection`).

    Attributes:
        name: ``"compiled"`` (the closed loop in the compiled kernel) or ``"python"``.
        reason: why that one: the kernel's build (cached or compiled now, with its time) and
            its self-test, or why the compiled path was not taken.
        integrator: what integrated a continuous run: ``"kernel BDF"`` (the kernel's own,
            :mod:`rled_control.compiled.integrate`) or ``"scipy <method>"``; ``None`` in
            sampled mode (and in records written before it was recorded).
    """

    name: str
    reason: str
    integrator: str | None = None

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary (``integrator`` only when there is one)."""
        data = {"name": self.name, "reason": self.reason}
        if self.integrator is not None:
            data["integrator"] = self.integrator
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> BackendRecord:
        """The record written by :meth:`to_json`."""
        integrator = data.get("integrator")
        return cls(
            name=str(data["name"]),
            reason=str(data["reason"]),
            integrator=None if integrator is None else str(integrator),
        )


@dataclass(frozen=True)
class RunRecord:
    """What one closed-loop run simulated.

    Attributes:
        arm: the arm (:meth:`ArmRecord.load` rebuilds it).
        actuators: the true motors.
        damping: the true damping matrix B, one row per joint. [N·m·s/rad]
        controller: the controller's type, settings and estimates.
        simulation: the integration settings.
        target: the set point X_d (m,). [m]
        q0: the initial joint positions (n,); q̇(0) and I(0) as in ``qd0``, ``I0``. [rad or m]
        qd0: the initial joint velocities (n,). [rad/s or m/s]
        I0: the initial currents (n,). [A]
        horizon: the requested simulated duration. [s]
        controller_state0: the controller state the run started from when it was given
            (a run that continues another), ``None`` for the controller's own initial state.
        stops: the plant's hard stops at the joint limits, or ``None`` (none enforced).
        scenario: the scenario it came from, or ``None`` for a direct
            :func:`~rled_control.simulation.run.run_closed_loop`.
        backend: which code computed it and why, or ``None`` (records written before the
            compiled path existed).
    """

    arm: ArmRecord
    actuators: Actuators
    damping: tuple[tuple[float, ...], ...]
    controller: ControllerRecord
    simulation: SimulationSettings
    target: tuple[float, ...]
    q0: tuple[float, ...]
    qd0: tuple[float, ...]
    I0: tuple[float, ...]  # noqa: N815 (paper symbol)
    horizon: float
    controller_state0: tuple[float, ...] | None = None
    stops: JointStops | None = None
    scenario: ScenarioRecord | None = None
    backend: BackendRecord | None = None

    @classmethod
    def of(
        cls,
        plant: RLEDPlant,
        controller: Controller,
        *,
        q0: ArrayLike,
        qd0: ArrayLike,
        I0: ArrayLike,  # noqa: N803 (paper symbol)
        horizon: float,
        settings: SimulationSettings,
        controller_state0: ArrayLike | None = None,
        scenario: ScenarioRecord | None = None,
        backend: BackendRecord | None = None,
    ) -> RunRecord:
        """The record of a run of ``controller`` on ``plant``."""
        return cls(
            arm=ArmRecord.of(plant.arm),
            actuators=plant.actuators,
            damping=tuple(_floats(row) for row in np.asarray(plant.damping, dtype=float)),
            controller=ControllerRecord(
                type=controller.name or type(controller).__name__,
                settings=controller.settings(),
                estimates=controller.estimate_info,
                parameter_names=tuple(controller.parameter_names),
            ),
            simulation=settings,
            target=_floats(controller.target),
            q0=_floats(q0),
            qd0=_floats(qd0),
            I0=_floats(I0),
            horizon=float(horizon),
            controller_state0=None if controller_state0 is None else _floats(controller_state0),
            stops=plant.stops,
            scenario=scenario,
            backend=backend,
        )

    @property
    def name(self) -> str | None:
        """The scenario's name, or ``None``."""
        return None if self.scenario is None else self.scenario.name

    def true_values(self, info: EstimateInfo) -> np.ndarray | None:
        """The true values of the quantity an estimate estimates, when the run knows them.

        The motors' constants are always known; the true kinematic parameters only for a
        run from a scenario (and only for the parameters the estimate has entries for).
        """
        if info.truth is None:
            return None
        if info.truth == "kinematic_parameters":
            known = {} if self.scenario is None else self.scenario.kinematic_parameters
            names = self.controller.parameter_names
            if len(names) != info.size or not all(name in known for name in names):
                return None
            return np.array([known[name] for name in names])
        values = np.asarray(getattr(self.actuators, info.truth), dtype=float)
        return values if values.shape == (info.size,) else None

    def to_json(self) -> dict[str, Any]:
        """JSON-able dictionary (inverse of :meth:`from_json`)."""
        return {
            "arm": self.arm.to_json(),
            "actuators": {
                "inductance": self.actuators.inductance.tolist(),
                "resistance": self.actuators.resistance.tolist(),
                "back_emf": self.actuators.back_emf.tolist(),
                "torque_constant": self.actuators.torque_constant.tolist(),
                "voltage_limit": None
                if self.actuators.voltage_limit is None
                else self.actuators.voltage_limit.tolist(),
                "rated_current": None
                if self.actuators.rated_current is None
                else self.actuators.rated_current.tolist(),
            },
            "damping": [list(row) for row in self.damping],
            "controller": self.controller.to_json(),
            "simulation": self.simulation.to_json(),
            "target": list(self.target),
            "q0": list(self.q0),
            "qd0": list(self.qd0),
            "I0": list(self.I0),
            "horizon": self.horizon,
            "controller_state0": None
            if self.controller_state0 is None
            else list(self.controller_state0),
            "stops": None if self.stops is None else self.stops.to_dict(),
            "scenario": None if self.scenario is None else self.scenario.to_json(),
            "backend": None if self.backend is None else self.backend.to_json(),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> RunRecord:
        """The record written by :meth:`to_json`.

        Raises:
            InvalidParameterError: a field is missing or refused by its type.
        """
        try:
            scenario = data["scenario"]
            stops = data.get("stops")
            backend = data.get("backend")
            state0 = data.get("controller_state0")
            return cls(
                arm=ArmRecord.from_json(data["arm"]),
                actuators=Actuators(**data["actuators"]),
                damping=tuple(_floats(row) for row in data["damping"]),
                controller=ControllerRecord.from_json(data["controller"]),
                simulation=SimulationSettings.from_json(data["simulation"]),
                target=_floats(data["target"]),
                q0=_floats(data["q0"]),
                qd0=_floats(data["qd0"]),
                I0=_floats(data["I0"]),
                horizon=float(data["horizon"]),
                controller_state0=None if state0 is None else _floats(state0),
                stops=None if stops is None else JointStops.from_dict(stops),
                scenario=None if scenario is None else ScenarioRecord.from_json(scenario),
                backend=None if backend is None else BackendRecord.from_json(backend),
            )
        except (KeyError, TypeError, AttributeError) as error:
            raise InvalidParameterError(
                "run record", sorted(data), f"unreadable: {error!r}"
            ) from None
