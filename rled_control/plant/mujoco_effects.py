r"""The motor effects the RLED model leaves out, as MuJoCo's ``dcmotor`` gives them.

Unmodelled motor effects (:class:`MotorEffects`, each off unless given): cogging, thermal
resistance drift, LuGre friction, rotor inertia (armature) and a gear ratio. With a gear ratio
:math:`N` the scenario's constants stay those seen at the joint (the motor-side constant is
:math:`K/N`); the ratio sets the side on which the other effects act: cogging has ``poles``
periods per *motor* turn (:math:`N q`), LuGre friction acts on the motor shaft (:math:`N`
times at the joint), and the rotor inertia is reflected as :math:`N^2 J`.
:func:`~rled_control.plant.mujoco_model.build_mujoco_model` puts them on each joint's motor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rled_control.errors import InvalidParameterError

__all__ = [
    "AMBIENT_TEMPERATURE",
    "COPPER_TEMPERATURE_COEFFICIENT",
    "REFERENCE_TEMPERATURE",
    "Cogging",
    "LuGre",
    "MotorEffects",
    "Thermal",
]

#: Temperature coefficient of copper's resistance near 20 °C, the windings' default [1/K].
COPPER_TEMPERATURE_COEFFICIENT = 0.0039
#: The temperature at which the scenario's R holds, by default [°C].
REFERENCE_TEMPERATURE = 25.0
#: The ambient (and initial winding) temperature, by default [°C].
AMBIENT_TEMPERATURE = 25.0


def _joint_vector(name: str, value: Any, n: int, *, positive: bool, allow_zero: bool) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,) or not np.all(np.isfinite(array)):
        raise InvalidParameterError(
            name,
            value,
            f"must be a finite number (for every joint) or {n} of them, one per joint; got "
            f"{array.size} value(s)",
        )
    if positive and not (np.all(array >= 0.0) if allow_zero else np.all(array > 0.0)):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidParameterError(name, value, f"every entry must be {bound}")
    return array


def _given(values: dict[str, Any], key: str, default: Any) -> Any:
    """``values[key]``, or ``default`` when it is absent or ``None``."""
    value = values.get(key)
    return default if value is None else value


def _temperature(name: str, value: Any, default: float) -> float:
    if value is None:
        return default
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = math.nan
    if not math.isfinite(number):
        raise InvalidParameterError(name, value, "must be a finite temperature in °C")
    return number


@dataclass(frozen=True)
class Cogging:
    """Cogging torque ``amplitude sin(poles θ + phase)``, θ the motor angle (N q).

    Attributes:
        amplitude: per joint, at the motor shaft.  # [N·m]
        poles: periods per motor turn, per joint (positive integers).
        phase: per joint.  # [rad]
    """

    amplitude: np.ndarray
    poles: np.ndarray
    phase: np.ndarray


@dataclass(frozen=True)
class Thermal:
    r"""Winding temperature and the resistance drift it causes.

    :math:`R(T) = R\,(1 + \alpha (T - T_{ref}))`, :math:`C \dot T = R(T) I^2 - (T - T_a)/R_{th}`;
    the winding starts at the ambient temperature.

    Attributes:
        resistance: thermal resistance winding to ambient :math:`R_{th}`.  # [K/W]
        capacitance: thermal capacitance :math:`C`.  # [J/K]
        coefficient: temperature coefficient of the resistance :math:`\alpha`.  # [1/K]
        reference: the temperature at which R is the scenario's.  # [°C]
        ambient: the ambient (and initial) temperature.  # [°C]
    """

    resistance: np.ndarray
    capacitance: np.ndarray
    coefficient: np.ndarray
    reference: float = REFERENCE_TEMPERATURE
    ambient: float = AMBIENT_TEMPERATURE


@dataclass(frozen=True)
class LuGre:
    """LuGre friction on the motor shaft (MuJoCo's ``dcmotor lugre``), per joint.

    Attributes:
        stiffness: bristle stiffness σ₀.  # [N·m/rad]
        damping: bristle damping σ₁.  # [N·m·s/rad]
        coulomb: Coulomb friction.  # [N·m]
        static: static (breakaway) friction, >= coulomb.  # [N·m]
        stribeck: Stribeck velocity.  # [rad/s]
    """

    stiffness: np.ndarray
    damping: np.ndarray
    coulomb: np.ndarray
    static: np.ndarray
    stribeck: np.ndarray


@dataclass(frozen=True)
class MotorEffects:
    """The motor effects the RLED model leaves out, each ``None`` (off) unless given.

    Attributes:
        cogging: cogging torque.
        thermal: thermal resistance drift.
        lugre: LuGre friction.
        armature: rotor inertia J at the motor shaft, per joint (reflected as N² J).  # [kg·m²]
        gear_ratio: motor turns per joint turn N, per joint (default 1).
    """

    cogging: Cogging | None = None
    thermal: Thermal | None = None
    lugre: LuGre | None = None
    armature: np.ndarray | None = None
    gear_ratio: np.ndarray | None = None

    @property
    def names(self) -> tuple[str, ...]:
        """The effects that are on."""
        return tuple(
            name
            for name in ("cogging", "thermal", "lugre", "armature", "gear_ratio")
            if getattr(self, name) is not None
        )

    @classmethod
    def from_values(cls, values: dict[str, Any], n: int) -> MotorEffects:
        """Effects from plain values (scalars apply to every joint).

        Args:
            values: ``{cogging: {amplitude, poles, phase}, thermal: {resistance, capacitance,
                coefficient, reference, ambient}, lugre: {stiffness, damping, coulomb, static,
                stribeck}, armature: J, gear_ratio: N}``, any subset. Optional, with their
                defaults: ``cogging.phase`` (0), ``thermal.coefficient``
                (:data:`COPPER_TEMPERATURE_COEFFICIENT`), ``thermal.reference``
                (:data:`REFERENCE_TEMPERATURE`), ``thermal.ambient``
                (:data:`AMBIENT_TEMPERATURE`), ``lugre.damping`` (0); ``None`` is the default.
            n: the number of joints.

        Raises:
            InvalidParameterError: a value of the wrong length or sign (its name says which,
                e.g. ``effects.thermal.capacitance``).
        """

        def vector(path: str, value: Any, allow_zero: bool = False) -> np.ndarray:
            return _joint_vector(f"effects.{path}", value, n, positive=True, allow_zero=allow_zero)

        cogging = thermal = lugre = None
        if values.get("cogging") is not None:
            c = values["cogging"]
            poles = vector("cogging.poles", c["poles"])
            if not np.all(poles == np.round(poles)):
                raise InvalidParameterError(
                    "effects.cogging.poles",
                    c["poles"],
                    "must be whole numbers > 0 (cogging periods per motor turn)",
                )
            phase = _joint_vector(
                "effects.cogging.phase", _given(c, "phase", 0.0), n, positive=False, allow_zero=True
            )
            cogging = Cogging(vector("cogging.amplitude", c["amplitude"]), poles, phase)
        if values.get("thermal") is not None:
            t = values["thermal"]
            thermal = Thermal(
                vector("thermal.resistance", t["resistance"]),
                vector("thermal.capacitance", t["capacitance"]),
                vector(
                    "thermal.coefficient",
                    _given(t, "coefficient", COPPER_TEMPERATURE_COEFFICIENT),
                ),
                _temperature("thermal.reference", t.get("reference"), REFERENCE_TEMPERATURE),
                _temperature("thermal.ambient", t.get("ambient"), AMBIENT_TEMPERATURE),
            )
        if values.get("lugre") is not None:
            f = values["lugre"]
            lugre = LuGre(
                vector("lugre.stiffness", f["stiffness"]),
                vector("lugre.damping", _given(f, "damping", 0.0), allow_zero=True),
                vector("lugre.coulomb", f["coulomb"], allow_zero=True),
                vector("lugre.static", f["static"], allow_zero=True),
                vector("lugre.stribeck", f["stribeck"]),
            )
            if np.any(lugre.static < lugre.coulomb):
                raise InvalidParameterError(
                    "effects.lugre.static",
                    f["static"],
                    f"the breakaway friction must be >= the Coulomb friction (coulomb = "
                    f"{lugre.coulomb.tolist()} N·m) on every joint",
                )
        armature = (
            None if values.get("armature") is None else vector("armature", values["armature"])
        )
        gear = (
            None if values.get("gear_ratio") is None else vector("gear_ratio", values["gear_ratio"])
        )
        return cls(cogging, thermal, lugre, armature, gear)
