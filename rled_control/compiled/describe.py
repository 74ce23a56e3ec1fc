"""The kernel's view of a run: the arm, the plant and the controller as flat arrays.

The floats are packed by the layouts declared once in :mod:`rled_control.compiled.packing`,
from which the kernel's C++ header of named spans is generated (``compiled/kernel/``, read
field by field by name); the integers and function addresses are listed by the comments of
the kernel's constructors (``Arm`` in ``arm.hpp``, ``SPID`` in ``spid.hpp``). Whatever the
kernel does not implement is refused with the reason, by :class:`NotCompiledError`, so that
the run falls back to the Python path and says why (:mod:`rled_control.compiled.selection`),
never computing something else:

* the plant must be an :class:`~rled_control.plant.rled_plant.RLEDPlant` (not a subclass), its
  methods not replaced on the instance, its joints of the kinds Pinocchio builds from a URDF chain
  (revolute, continuous, prismatic; aligned or not);
* the controller must have a describer in :data:`CONTROLLERS` (today SP-ID, exactly
  :class:`~rled_control.controllers.spid.law.SPIDController` with the settings, gains (the
  composite term's Γ among them), saturations, barrier, velocity shaping and reference path
  it knows: the
  moving set-point, its feed-forward and the null-space term, with τ last in step 1's
  head of the state), its methods not
  replaced on the instance, and a regressor with the C backend (whose compiled functions the
  kernel calls).

A new controller joins by a ``ControllerKernel`` subclass in the C++ sources, a code, a
float layout in :mod:`~rled_control.compiled.packing` and a describer here; a new feature
of SP-ID (a new gain, setting or saturation) is refused until the kernel has it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.compiled import packing
from rled_control.compiled.layout import Dimensions
from rled_control.controllers.base import Controller
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.reference_path import ReferencePath
from rled_control.controllers.parts.saturation import LinearSaturation, Tanh
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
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
    {
        "gains",
        "initial_estimates",
        "bounds",
        "saturation",
        "adapt",
        "limit_avoidance",
        "reference_path",
        "velocity_shaping",
    }
)
#: The SP-ID gains the kernel implements (their sizes and order: rled_control.compiled.packing):
#: a gain added to SPIDGains later is refused until the kernel implements it.
SPID_GAINS = frozenset(packing.SPID_GAIN_SIZES)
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
    idx_q, idx_v, nq. Floats: :data:`~rled_control.compiled.packing.ARM_FLOATS` (gravity,
    each joint's placement, axis and body, the tip frame's placement).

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
    per_joint: dict[str, list[Any]] = {
        name: []
        for name in (
            "joint_rotation",
            "joint_translation",
            "joint_axis",
            "body_mass",
            "body_lever",
            "body_inertia",
            "armature",
        )
    }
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
        per_joint["joint_rotation"].append(_floats(placement.rotation))
        per_joint["joint_translation"].append(_floats(placement.translation))
        per_joint["joint_axis"].append(_floats(getattr(concrete, "axis", np.zeros(3))))
        per_joint["body_mass"].append(_floats(inertia.mass))
        per_joint["body_lever"].append(_floats(inertia.lever))
        per_joint["body_inertia"].append(_floats(inertia.inertia))
        per_joint["armature"].append(_floats(model.armature[joint.idx_v]))
    values: dict[str, Any] = {
        "gravity": _floats(model.gravity.linear),
        **{name: np.concatenate(blocks) for name, blocks in per_joint.items()},
        "tip_rotation": _floats(frame.placement.rotation),
        "tip_translation": _floats(frame.placement.translation),
    }
    floats = packing.ARM_FLOATS.pack(values, Dimensions(n, int(arm.m)))
    return _integers(integers), floats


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
    n = int(plant.n)
    damping = np.broadcast_to(np.asarray(plant.damping, dtype=float), (n, n))
    diagonal = not np.any(damping - np.diag(np.diag(damping)))
    zeros = np.zeros(n)
    stops = plant.stops
    if stops is not None and type(stops) is not JointStops:
        raise NotCompiledError(f"the stops are a {type(stops).__name__}, not JointStops")
    limit = motors.voltage_limit
    values: dict[str, Any] = {
        "torque_constant": motors.torque_constant,
        "resistance": motors.resistance,
        "back_emf": motors.back_emf,
        "inverse_inductance": 1.0 / motors.inductance,
        "damping_is_diagonal": 1.0 if diagonal else 0.0,
        "damping": damping,
        "stops_present": 0.0 if stops is None else 1.0,
        "stop_lower": zeros if stops is None else stops.lower,
        "stop_upper": zeros if stops is None else stops.upper,
        "stop_stiffness": zeros if stops is None else stops.stiffness,
        "stop_damping": zeros if stops is None else stops.damping,
        "voltage_limited": 0.0 if limit is None else 1.0,
        "voltage_limit": zeros if limit is None else limit,
    }
    return packing.PLANT_FLOATS.pack(values, Dimensions(n, int(plant.m)))


@dataclass(frozen=True)
class ControllerDescription:
    """A controller as the kernel's code, integers, function addresses and floats."""

    code: int
    integers: np.ndarray
    pointers: np.ndarray
    floats: np.ndarray


def describe_spid(controller: SPIDController) -> ControllerDescription:
    """An SP-ID controller as the kernel reads it (``SPID`` in ``kernel/spid.hpp``).

    Its floats are :data:`~rled_control.compiled.packing.SPID_FLOATS` at k = the reference
    path's knots (0 without a path), its integers n, m, l, adapt, the saturation's code, the
    barrier and composite flags and k.

    Raises:
        NotCompiledError: settings or gains the kernel does not know (one added to SP-ID after
            the kernel, say), a saturation or barrier of another kind, or a
            regressor without the C backend.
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
    law = controller.desired_current_law
    path = law.reference_path
    clock = 0 if path is None else 1  # τ, the path's clock, ends step 1's head
    if controller.state_size != 7 * n + l + clock:
        expected = "7n + l" if path is None else "7n + l + 1 (τ with the reference path)"
        raise NotCompiledError(
            f"the SP-ID state has {controller.state_size} entries, not {expected}"
        )
    composite = law.composite  # adapting with some Γ entry > 0 (DesiredCurrentLaw)
    if composite and "position_regressor" not in addresses:
        raise NotCompiledError("the regressor has no compiled Y_h (the composite term needs it)")

    if isinstance(saturation, LinearSaturation):
        shape = (saturation.gamma, saturation.knee)
    else:
        shape = (0.0, 0.0)  # tanh has no parameters
    bounds = controller.bounds
    zeros = np.zeros(n)
    values: dict[str, Any] = {
        "saturation_gamma": shape[0],
        "saturation_knee": shape[1],
        **{name: getattr(gains, name) for name in packing.SPID_FLOATS.names if name in SPID_GAINS},
        "Gamma": law.gains().Gamma,  # the law's Γ, sized (m,)
        "theta_J_min": bounds.theta_J_min,
        "theta_J_max": bounds.theta_J_max,
        "theta_K_min": bounds.theta_K_min,
        "target": controller.target,
        "barrier_upper_edge": zeros if barrier is None else barrier.upper - barrier.width,
        "barrier_lower_edge": zeros if barrier is None else barrier.lower + barrier.width,
        "barrier_inverse_width": zeros if barrier is None else 1.0 / barrier.width,
        "barrier_strength": zeros if barrier is None else barrier.strength,
        **_shaping_values(law.velocity_shaping),
        **_path_values(path, n, l),
    }
    knots = 0 if path is None else len(path.trajectory.times)
    integers = [n, m, l, int(controller.adapt), SATURATION_CODES[type(saturation)]]
    integers += [int(barrier is not None), int(composite), knots]
    names = ("position", "jacobian", "regressor", "jacobian_dot")
    pointers = [addresses[name] for name in names]
    pointers.append(addresses.get("position_regressor", 0) if composite else 0)
    return ControllerDescription(
        code=SPID_CODE,
        integers=_integers(integers),
        pointers=_integers(pointers),
        floats=packing.SPID_FLOATS.pack(values, Dimensions(n, m, l, knots)),
    )


def _shaping_values(shaping: VelocityShaping | None) -> dict[str, float]:
    """The velocity shaping's fields of :data:`~rled_control.compiled.packing.SHAPING_FIELDS`."""
    if shaping is None:
        names = ("present", "nu", "damping", "metric_gain", "inverse_speed_limit")
        return {"shaping_scale": 1.0, **{f"shaping_{name}": 0.0 for name in names}}
    return {
        "shaping_present": 1.0,
        "shaping_nu": shaping.nu,
        "shaping_damping": shaping.damping,
        "shaping_scale": shaping.scale,
        "shaping_metric_gain": shaping.metric_gain,
        "shaping_inverse_speed_limit": 1.0 / shaping.speed_limit,  # 0.0 for inf
    }


def _path_values(path: ReferencePath | None, n: int, l: int) -> dict[str, Any]:  # noqa: E741
    """The reference path's fields of :data:`~rled_control.compiled.packing.PATH_FIELDS`.

    Raises:
        NotCompiledError: a path planned for another number of joints or parameters.
    """
    if path is None:
        return {
            "path_feed_forward": 0.0,
            "path_null_space_gain": 0.0,
            "path_theta_J": np.zeros(l),
            "path_times": np.zeros(0),
            "path_positions": np.zeros(0),
            "path_velocities": np.zeros(0),
        }
    trajectory = path.trajectory
    if trajectory.dof != n or path.theta_J.size != l:
        raise NotCompiledError(
            f"the reference path has {trajectory.dof} joints and {path.theta_J.size} lengths "
            f"for n = {n}, l = {l}"
        )
    return {
        "path_feed_forward": 1.0 if path.feed_forward else 0.0,
        "path_null_space_gain": path.null_space_gain,
        "path_theta_J": path.theta_J,
        "path_times": trajectory.times,
        "path_positions": trajectory.positions,
        "path_velocities": trajectory.velocities,
    }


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
