"""The kernel's view of a run: the arm, the plant and the controller as flat arrays.

The compiled kernel (``closed_loop.cpp``) reads each description in the order written here;
the comments of its constructors (``Arm``, ``Plant``, ``SPID``) list the same fields.
Whatever the kernel does not implement is refused with the reason, by
:class:`NotCompiledError`, so that the run falls back to the Python path and says why
(:mod:`rled_control.compiled.selection`), never computing something else:

* the plant must be an :class:`~rled_control.plant.rled_plant.RLEDPlant` (not a subclass), its
  methods not replaced on the instance, its joints of the kinds Pinocchio builds from a URDF chain
  (revolute, continuous, prismatic; aligned or not);
* the controller must have a describer in :data:`CONTROLLERS` (today SP-ID, exactly
  :class:`~rled_control.controllers.spid.law.SPIDController` with the settings, gains (the
  composite term's Γ among them), saturations and barrier it knows), its methods not
  replaced on the instance, and a regressor with the C backend (whose compiled functions the
  kernel calls).

A new controller joins by a ``ControllerKernel`` subclass in the C++ source, a code, and a
describer here; a new feature of SP-ID (a new gain, setting or saturation) is refused until
the kernel has it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.controllers.base import Controller
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import LinearSaturation, Tanh
from rled_control.controllers.spid.law import SPIDController
from rled_control.errors import RLEDControlError
from rled_control.plant.joint_stops import JointStops
from rled_control.plant.rled_plant import RLEDPlant

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel

__all__ = [
    "CONTROLLERS",
    "JOINT_CODES",
    "ControllerDescription",
    "LoopDescription",
    "NotCompiledError",
    "describe_arm",
    "describe_loop",
    "describe_plant",
    "describe_spid",
]

#: Pinocchio joint kinds the kernel rebuilds, by ``JointModel.shortname()``, and their codes.
JOINT_CODES: dict[str, int] = {
    "JointModelRX": 0,
    "JointModelRY": 1,
    "JointModelRZ": 2,
    "JointModelRevoluteUnaligned": 3,
    "JointModelPX": 4,
    "JointModelPY": 5,
    "JointModelPZ": 6,
    "JointModelPrismaticUnaligned": 7,
    "JointModelRUBX": 8,
    "JointModelRUBY": 9,
    "JointModelRUBZ": 10,
    "JointModelRevoluteUnboundedUnaligned": 11,
}
#: Saturation codes of the kernel, by exact type.
SATURATION_CODES: dict[type, int] = {Tanh: 0, LinearSaturation: 1}
#: Controller codes of the kernel.
SPID_CODE = 0
#: The SP-ID settings (``SPIDController.settings()``) and gains the kernel implements.
SPID_SETTINGS = frozenset(
    {"gains", "initial_estimates", "bounds", "saturation", "adapt", "limit_avoidance"}
)
#: Written out, not read from SPIDGains: a gain added to SP-ID later is refused until the
#: kernel implements it.
SPID_GAINS = frozenset(
    {
        "k_p",
        "K_v",
        "K_I",
        "Lambda",
        "alpha",
        "K_D",
        "L_1",
        "L_2",
        "L_L",
        "L_R",
        "L_E",
        "L_N",
        "allow_zero_integral",
        "Gamma",
    }
)
#: Methods whose replacement on an instance the kernel could not follow.
PLANT_METHODS = ("derivative", "measure")
CONTROLLER_METHODS = ("step", "advance", "evaluate_many", "estimates_many", "initial_state")


class NotCompiledError(RLEDControlError, ValueError):
    """The kernel does not implement something the run needs; ``reason`` says what."""

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


def _floats(values: Any) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=float).ravel())


def _integers(values: Any) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(values, dtype=np.int64).ravel())


def _replaced(instance: object, names: tuple[str, ...]) -> list[str]:
    return [name for name in names if name in vars(instance)]


def describe_arm(arm: ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """The arm's Pinocchio model as the kernel's (integers, floats).

    Integers: n, m, the tip's parent joint, the task axes, then per joint its code, parent,
    idx_q, idx_v, nq. Floats: gravity, then per joint its placement (rotation row-major,
    translation), axis (zeros for an aligned joint), mass, lever, rotational inertia,
    armature; then the tip frame's placement.

    Raises:
        NotCompiledError: a joint kind the kernel does not rebuild, or a model whose joints
            are not one velocity each.
    """
    model = arm.pinocchio_model
    n = int(arm.n)
    if model.nv != n or model.njoints != n + 1:
        raise NotCompiledError(
            f"the arm's Pinocchio model has nv = {model.nv} and {model.njoints - 1} joints "
            f"for n = {n}"
        )
    frame = model.frames[arm.tip_frame_id]
    integers: list[int] = [n, int(arm.m), int(frame.parentJoint), *arm.task_axis_indices]
    floats: list[float] = list(np.asarray(model.gravity.linear, dtype=float))
    for index in range(1, model.njoints):
        joint = model.joints[index]
        kind = joint.shortname()
        if kind not in JOINT_CODES or joint.nv != 1:
            raise NotCompiledError(
                f"joint {model.names[index]!r} is a {kind}; the kernel rebuilds "
                f"{sorted(JOINT_CODES)}"
            )
        integers += [JOINT_CODES[kind], int(model.parents[index]), joint.idx_q, joint.idx_v]
        integers.append(joint.nq)
        placement = model.jointPlacements[index]
        inertia = model.inertias[index]
        concrete = joint.extract()
        axis = np.asarray(getattr(concrete, "axis", np.zeros(3)), dtype=float)
        floats += list(np.asarray(placement.rotation, dtype=float).ravel())
        floats += list(np.asarray(placement.translation, dtype=float))
        floats += list(axis)
        floats.append(float(inertia.mass))
        floats += list(np.asarray(inertia.lever, dtype=float))
        floats += list(np.asarray(inertia.inertia, dtype=float).ravel())
        floats.append(float(model.armature[joint.idx_v]))
    floats += list(np.asarray(frame.placement.rotation, dtype=float).ravel())
    floats += list(np.asarray(frame.placement.translation, dtype=float))
    return _integers(integers), _floats(floats)


def describe_plant(plant: RLEDPlant) -> np.ndarray:
    """The plant's motors, damping, stops and voltage limit as the kernel's floats.

    Raises:
        NotCompiledError: not exactly an :class:`RLEDPlant`, a method replaced on it, or
            stops of another kind than :class:`JointStops`.
    """
    if type(plant) is not RLEDPlant:
        raise NotCompiledError(f"the plant is a {type(plant).__name__}, not an RLEDPlant")
    replaced = _replaced(plant, PLANT_METHODS)
    if replaced:
        raise NotCompiledError(f"the plant's {replaced} were replaced on the instance")
    motors = plant.actuators
    damping = np.asarray(plant.damping, dtype=float)
    diagonal = not np.any(damping - np.diag(np.diag(damping)))
    values: list[Any] = [
        motors.torque_constant,
        motors.resistance,
        motors.back_emf,
        1.0 / motors.inductance,
        [1.0 if diagonal else 0.0],
        np.diag(damping) if diagonal else damping,
    ]
    stops = plant.stops
    if stops is None:
        values.append([0.0])
    else:
        if type(stops) is not JointStops:
            raise NotCompiledError(f"the stops are a {type(stops).__name__}, not JointStops")
        values += [[1.0], stops.lower, stops.upper, stops.stiffness, stops.damping]
    limit = motors.voltage_limit
    values += [[0.0]] if limit is None else [[1.0], limit]
    return np.concatenate([_floats(value) for value in values])


@dataclass(frozen=True)
class ControllerDescription:
    """A controller as the kernel's code, integers, function addresses and floats."""

    code: int
    integers: np.ndarray
    pointers: np.ndarray
    floats: np.ndarray


def describe_spid(controller: SPIDController) -> ControllerDescription:
    """An SP-ID controller as the kernel reads it (``SPID`` in ``closed_loop.cpp``).

    Raises:
        NotCompiledError: settings or gains the kernel does not know (one added to SP-ID after
            the kernel, say), a saturation or barrier of another kind, or a regressor without the
            C backend.
    """
    if getattr(controller, "torque_adaptation", "paper") != "paper":
        raise NotCompiledError(
            f"the torque-constant law torque_adaptation = {controller.torque_adaptation!r} "
            "((13c), DESIGN.md section 11) is not compiled (compiled: the paper's (13))"
        )
    unknown = sorted(set(controller.settings()) - SPID_SETTINGS)
    if unknown:
        raise NotCompiledError(f"the SP-ID settings {unknown} are not compiled")
    gains = controller.gains
    unknown = sorted({f.name for f in fields(gains)} - SPID_GAINS)
    if unknown:
        raise NotCompiledError(f"the SP-ID gains {unknown} are not compiled")
    saturation = controller.saturation
    if type(saturation) not in SATURATION_CODES:
        raise NotCompiledError(
            f"the saturation {type(saturation).__name__} is not compiled (compiled: "
            f"{sorted(kind.__name__ for kind in SATURATION_CODES)})"
        )
    barrier = controller.limit_avoidance
    if barrier is not None and type(barrier) is not LimitAvoidance:
        raise NotCompiledError(f"the barrier {type(barrier).__name__} is not compiled")
    addresses = getattr(controller.regressor, "c_function_addresses", lambda: None)()
    if addresses is None:
        raise NotCompiledError(
            "the regressor evaluates in Python (no C functions for the kernel to call)"
        )
    n, m, l = controller.n, controller.m, controller.l  # noqa: E741
    if controller.state_size != 7 * n + l:
        raise NotCompiledError(f"the SP-ID state has {controller.state_size} entries, not 7n + l")
    law = controller.desired_current_law
    composite = law.composite  # adapting with some Γ entry > 0 (DesiredCurrentLaw)
    if composite and "position_regressor" not in addresses:
        raise NotCompiledError("the regressor has no compiled Y_h (the composite term needs it)")

    def per(value: Any, size: int) -> np.ndarray:
        return np.broadcast_to(np.asarray(value, dtype=float), (size,))

    shape = (
        [saturation.gamma, saturation.knee]
        if isinstance(saturation, LinearSaturation)
        else [0.0, 0.0]
    )
    bounds = controller.bounds
    values: list[Any] = [
        shape,
        [gains.k_p, gains.alpha],
        *(per(getattr(gains, name), n) for name in ("K_v", "K_I", "Lambda", "K_D")),
        per(gains.L_1, l),
        *(per(getattr(gains, name), n) for name in ("L_2", "L_L", "L_R", "L_E", "L_N")),
        bounds.theta_J_min,
        bounds.theta_J_max,
        [bounds.theta_K_min],
        controller.target,
        per(law.gains().Gamma, m),
    ]
    if barrier is not None:
        values += [
            barrier.upper - barrier.width,
            barrier.lower + barrier.width,
            1.0 / barrier.width,
            barrier.strength,
        ]
    integers = [n, m, l, int(controller.adapt), SATURATION_CODES[type(saturation)]]
    integers += [int(barrier is not None), int(composite)]
    names = ("position", "jacobian", "regressor", "jacobian_dot")
    pointers = [addresses[name] for name in names]
    pointers.append(addresses.get("position_regressor", 0) if composite else 0)
    return ControllerDescription(
        code=SPID_CODE,
        integers=_integers(integers),
        pointers=_integers(pointers),
        floats=np.concatenate([_floats(value) for value in values]),
    )


#: The describer of each controller type the kernel implements (exact types).
CONTROLLERS: dict[type, Callable[[Any], ControllerDescription]] = {
    SPIDController: describe_spid,
}


@dataclass(frozen=True)
class LoopDescription:
    """Everything the kernel's ``new_loop`` takes for one run."""

    arm_integers: np.ndarray
    arm_floats: np.ndarray
    plant_floats: np.ndarray
    controller: ControllerDescription


def describe_loop(plant: RLEDPlant, controller: Controller) -> LoopDescription:
    """The kernel's description of ``plant`` and ``controller``.

    Raises:
        NotCompiledError: anything the kernel does not implement (the reason names it).
    """
    describer = CONTROLLERS.get(type(controller))
    if describer is None:
        raise NotCompiledError(
            f"the controller {type(controller).__name__} has no compiled kernel (compiled: "
            f"{sorted(kind.__name__ for kind in CONTROLLERS)})"
        )
    sizes = (getattr(controller, "n", None), getattr(controller, "m", None))
    if sizes != (plant.n, plant.m):
        raise NotCompiledError(
            f"the controller's (n, m) = {sizes} differ from the plant's {(plant.n, plant.m)}"
        )
    replaced = _replaced(controller, CONTROLLER_METHODS)
    if replaced:
        raise NotCompiledError(f"the controller's {replaced} were replaced on the instance")
    plant_floats = describe_plant(plant)
    arm_integers, arm_floats = describe_arm(plant.arm)
    return LoopDescription(arm_integers, arm_floats, plant_floats, describer(controller))
