r"""The MuJoCo model of an RLED arm: the URDF through MuJoCo's importer, one ``dcmotor`` a joint.

:func:`build_mujoco_model` turns an :class:`~rled_control.arm.model.ArmModel` (its URDF text),
the true motors and the damping into a compiled ``mujoco.MjModel`` whose rigid body is the one
Pinocchio holds and whose motors are the plant's (paper eq. 5). What it does to the URDF and to
MuJoCo's defaults, and why:

* **The importer's own reading.** The URDF text goes through ``mujoco.MjSpec.from_string``
  (MuJoCo's URDF importer). It merges every fixed link into the body it hangs from (as
  Pinocchio does) and computes the merged inertia in double precision; the compiled model's
  ``body_mass``, ``body_inertia``, ``body_ipos`` and ``body_iquat`` are used as they are (no
  text round trip: ``mj_saveLastXML`` would round them to 6 digits). ``inertiafromgeom`` is
  switched off so that a link without ``<inertial>`` is massless, as in Pinocchio.
* **Effort limits are not applied.** The importer reads ``<limit effort>`` as the joint's
  actuator force range, which clips the motor torque; the RLED plant applies none, so the
  range is switched off on every joint (:attr:`MuJoCoModel.stripped_effort_limits` lists what
  was dropped; the voltage limit, if any, is the plant's input clip as on Pinocchio).
* **The chain only.** Joints the arm locks (off the chain to the tip, or named in
  ``locked_joints``) are removed from the spec, their bodies placed at the locked value, so
  that MuJoCo's degrees of freedom are the arm's, in its order.
* **Motors.** One ``dcmotor`` per joint with the scenario's L, R and a single constant
  :math:`K = \sqrt{K_N K_E}`. MuJoCo's ``dcmotor`` has one constant (with ``motorconst =
  (K_t, K_e)`` it uses their geometric mean); ``K_N \ne K_E`` is handled exactly by a change of
  units of the current: MuJoCo's current is :math:`I' = c I` and its voltage :math:`u' = c u`
  with :math:`c = \sqrt{K_N / K_E}`, so that :math:`K I' = K_N I` at the joint and
  :math:`L \dot I = u - R I - K_E \dot q` (divide MuJoCo's equation by :math:`c`). The thermal
  model's resistance and capacitance are rescaled by :math:`1/c^2` and :math:`c^2` so that it
  still heats by :math:`R I^2`. :class:`MuJoCoModel` holds :math:`c` per joint.
* **Damping.** The plant's diagonal :math:`B` is MuJoCo's joint damping (a full matrix is
  refused: MuJoCo's joint damping is per joint).
* **Joint limits** are MuJoCo limit constraints at the URDF's finite limits when the plant
  has stops (``joint_limits.stops``), none otherwise (the paper's model).
* **Self-contact.** With ``contacts`` on, the URDF's ``<collision>`` geometry collides except
  on the same body or between adjacent bodies (one moving joint apart), the rule of
  :mod:`rled_control.arm.collision`, and except the ``ignored_pairs`` (URDF link names).
  With contacts off, no collision geometry is loaded at all. Each geom is named
  ``<link>#<index>`` (its URDF link: the importer merges fixed links' geoms into one body), so
  that a contact is reported by the URDF links that touch. Contacts are stiffer than MuJoCo's
  defaults (:data:`CONTACT_TIMECONST`, :data:`CONTACT_IMPEDANCE`), for the plant's fine step.

Unmodelled motor effects (:class:`MotorEffects`, each off unless given): cogging, thermal
resistance drift, LuGre friction, rotor inertia (armature) and a gear ratio. With a gear ratio
:math:`N` the scenario's constants stay those seen at the joint (the motor-side constant is
:math:`K/N`); the ratio sets the side on which the other effects act: cogging has ``poles``
periods per *motor* turn (:math:`N q`), LuGre friction acts on the motor shaft (:math:`N`
times at the joint), and the rotor inertia is reflected as :math:`N^2 J`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np

from rled_control.errors import InvalidParameterError, RLEDControlError

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.plant.actuators import Actuators

__all__ = [
    "AMBIENT_TEMPERATURE",
    "CONTACT_IMPEDANCE",
    "COPPER_TEMPERATURE_COEFFICIENT",
    "REFERENCE_TEMPERATURE",
    "CONTACT_TIMECONST",
    "GEOM_NAME_SEPARATOR",
    "INTEGRATORS",
    "Cogging",
    "LuGre",
    "MotorEffects",
    "MuJoCoModel",
    "MuJoCoUnavailableError",
    "Thermal",
    "build_mujoco_model",
    "import_mujoco",
]

#: MuJoCo's integrators by the name a scenario gives (``plant.integrator``).
INTEGRATORS = ("Euler", "RK4", "implicit", "implicitfast")
#: Time constant of MuJoCo's soft contact (``solref``, critically damped) [s]. MuJoCo's default,
#: 0.02 s, suits its 2 ms step; the plant steps at 0.1 ms and an arm driven into itself by its
#: motors sank 19 mm into the other link with it (tests/test_mujoco_contacts.py's scenario). At 1
#: ms the deepest penetration there is 1.0 mm, most of it during the impact, and the contact
#: stays stable. MuJoCo lengthens it to 2 time steps when the step is longer than 0.5 ms.
CONTACT_TIMECONST = 1e-3
#: MuJoCo's contact impedance (``solimp``: d from 0.99 to 0.999 over the first 1 mm of
#: penetration): the fraction of the constraint force that is not softened; MuJoCo's default
#: (0.9, 0.95, 0.001) lets a contact yield five to ten times as much under a steady push.
CONTACT_IMPEDANCE = (0.99, 0.999, 0.001, 0.5, 2.0)
#: Temperature coefficient of copper's resistance near 20 °C, the windings' default [1/K].
COPPER_TEMPERATURE_COEFFICIENT = 0.0039
#: The temperature at which the scenario's R holds, by default [°C].
REFERENCE_TEMPERATURE = 25.0
#: The ambient (and initial winding) temperature, by default [°C].
AMBIENT_TEMPERATURE = 25.0
#: Between a geom's URDF link name and its index in the link (the geom names MuJoCo gets).
GEOM_NAME_SEPARATOR = "#"


class MuJoCoUnavailableError(RLEDControlError, ImportError):
    """The ``mujoco`` package is not installed (``pip install 'rled-control[mujoco]'``).

    Attributes:
        reason: the import error's text.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(
            f"the MuJoCo engine needs the 'mujoco' package (pip install 'rled-control[mujoco]'): "
            f"{reason}"
        )


def import_mujoco() -> Any:
    """The ``mujoco`` module.

    Raises:
        MuJoCoUnavailableError: it is not installed.
    """
    try:
        import mujoco
    except ImportError as error:
        raise MuJoCoUnavailableError(str(error)) from None
    return mujoco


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


@dataclass(frozen=True, eq=False)
class MuJoCoModel:
    """A compiled MuJoCo model of an RLED arm and how its arrays map onto the plant's.

    Attributes:
        model: the ``mujoco.MjModel``.
        qpos: MuJoCo's qpos index of each of the arm's joints, (n,).
        dof: its dof (qvel) index, (n,).
        current: the act index of each motor's current, (n,).
        current_scale: c = √(K_N / K_E): MuJoCo's current and voltage are c I and c u, (n,).
        stripped_effort_limits: {joint: the URDF effort limit switched off} [N·m or N].
        contact_pairs: the number of geom pairs that may collide (0 with contacts off).
        geom_links: the URDF link of each MuJoCo geom (its body's first link).
        effects: the motor effects in the model.
    """

    model: Any
    qpos: np.ndarray
    dof: np.ndarray
    current: np.ndarray
    current_scale: np.ndarray
    stripped_effort_limits: dict[str, float]
    contact_pairs: int
    geom_links: tuple[str, ...]
    effects: MotorEffects = field(default_factory=MotorEffects)


def _prepared_urdf(arm: ArmModel, contacts: bool) -> str:
    """The URDF text for MuJoCo's importer: no visuals, collision meshes by absolute path."""
    from rled_control.arm.model import resolve_mesh_uri

    root = ElementTree.fromstring(arm.urdf_text)
    urdf_dir = Path(arm.urdf_path).parent
    for link in root.findall("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        for index, collision in enumerate(link.findall("collision")):
            if not contacts:
                link.remove(collision)
                continue
            # the geom's name says its URDF link (the importer merges fixed links' geoms
            # into one body); unique, as link names are
            collision.set("name", f"{link.get('name')}{GEOM_NAME_SEPARATOR}{index}")
            for mesh in collision.findall("geometry/mesh"):
                uri = mesh.get("filename", "")
                path = resolve_mesh_uri(uri, urdf_dir, arm.package_dirs)
                if path is None:
                    from rled_control.errors import MeshNotFoundError

                    raise MeshNotFoundError(uri, [str(d) for d in arm.package_dirs])
                mesh.set("filename", str(Path(path).resolve()))
    for existing in root.findall("mujoco"):
        root.remove(existing)
    extension = ElementTree.SubElement(root, "mujoco")
    ElementTree.SubElement(
        extension, "compiler", {"strippath": "false", "discardvisual": "true", "fusestatic": "true"}
    )
    return ElementTree.tostring(root, encoding="unicode")


def _quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    return np.asarray(r @ v)


def _lock(mujoco: Any, spec: Any, joint: Any, value: float) -> None:
    """Remove ``joint`` from the spec, its body placed at the joint value ``value``."""
    body = joint.parent
    if value != 0.0:
        axis = np.array(joint.axis, dtype=float)
        axis /= np.linalg.norm(axis)
        body_quat = np.array(body.quat, dtype=float)
        body_quat /= np.linalg.norm(body_quat)
        if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
            body.pos = np.array(body.pos) + _rotate(body_quat, axis * value)
        else:
            half = 0.5 * value
            turn = np.concatenate(([math.cos(half)], math.sin(half) * axis))
            pivot = np.array(joint.pos, dtype=float)
            body.pos = np.array(body.pos) + _rotate(body_quat, pivot - _rotate(turn, pivot))
            body.quat = _quat_multiply(body_quat, turn)
    spec.delete(joint)


def _diagonal_damping(damping: Any, n: int) -> np.ndarray:
    b = np.asarray(damping, dtype=float)
    if b.shape == (n, n):
        if np.any(b - np.diag(np.diag(b))):
            raise InvalidParameterError(
                "damping",
                damping,
                "the MuJoCo engine needs a diagonal damping B (MuJoCo's joint damping is per "
                "joint); give n values",
            )
        b = np.diag(b)
    if b.shape != (n,) or not np.all(b > 0.0):
        raise InvalidParameterError("damping", damping, f"must be {n} positive values")
    return b


def build_mujoco_model(
    arm: ArmModel,
    actuators: Actuators,
    damping: Any,
    *,
    limits: bool,
    contacts: bool,
    timestep: float,
    integrator: str = "RK4",
    effects: MotorEffects | None = None,
    ignored_pairs: tuple[tuple[str, str], ...] = (),
) -> MuJoCoModel:
    """Compile the MuJoCo model of ``arm`` with ``actuators`` (rules in the module docstring).

    Args:
        arm: the true arm (its URDF text, locked joints and joint order are used).
        actuators: the true motors.
        damping: the viscous damping B, diagonal: (n,) or a diagonal (n, n).  # [N·m·s/rad]
        limits: MuJoCo limit constraints at the arm's finite joint limits.
        contacts: self-contact from the URDF's ``<collision>`` geometry.
        timestep: MuJoCo's time step.  # [s]
        integrator: one of :data:`INTEGRATORS`.
        effects: the unmodelled motor effects (none when ``None``).
        ignored_pairs: URDF link pairs that never collide (in either order).

    Raises:
        MuJoCoUnavailableError: ``mujoco`` is not installed.
        InvalidParameterError: a non-diagonal damping, a bad timestep or integrator.
        UnsupportedChainError: MuJoCo's model does not have the arm's joints.
    """
    mujoco = import_mujoco()
    from rled_control.errors import UnsupportedChainError

    n = arm.n
    if not (math.isfinite(timestep) and timestep > 0.0):
        raise InvalidParameterError("timestep", timestep, "must be a positive number of seconds")
    if integrator not in INTEGRATORS:
        raise InvalidParameterError("integrator", integrator, f"must be one of {INTEGRATORS}")
    b = _diagonal_damping(damping, n)
    effects = MotorEffects() if effects is None else effects
    spec = mujoco.MjSpec.from_string(_prepared_urdf(arm, contacts))
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    spec.option.gravity = np.asarray(arm.gravity, dtype=float)
    spec.option.timestep = float(timestep)
    spec.option.integrator = {
        "Euler": mujoco.mjtIntegrator.mjINT_EULER,
        "RK4": mujoco.mjtIntegrator.mjINT_RK4,
        "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
        "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    }[integrator]
    if not contacts:
        spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    moving = set(arm.joint_names)
    stripped: dict[str, float] = {}
    for joint in list(spec.joints):
        if joint.name not in moving:
            _lock(mujoco, spec, joint, float(arm.locked_joints.get(joint.name, 0.0)))
    for equality in list(spec.equalities):  # the importer's <mimic> of a removed joint
        if equality.name1 not in moving or (equality.name2 and equality.name2 not in moving):
            spec.delete(equality)
    joints = {joint.name: joint for joint in spec.joints}
    missing = [name for name in arm.joint_names if name not in joints]
    if missing:
        raise UnsupportedChainError(f"MuJoCo's URDF import has no joints {missing}")
    gear = np.ones(n) if effects.gear_ratio is None else effects.gear_ratio
    scale = np.sqrt(actuators.torque_constant / actuators.back_emf)
    constant = np.sqrt(actuators.torque_constant * actuators.back_emf)
    for k, name in enumerate(arm.joint_names):
        joint = joints[name]
        if joint.actfrclimited != mujoco.mjtLimited.mjLIMITED_FALSE and np.any(
            np.array(joint.actfrcrange) != 0.0
        ):
            stripped[name] = float(np.max(np.abs(joint.actfrcrange)))
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.damping = [float(b[k]), 0.0, 0.0]
        joint.armature = 0.0
        lower, upper = float(arm.lower_limits[k]), float(arm.upper_limits[k])
        if limits and math.isfinite(lower) and math.isfinite(upper):
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [lower, upper]
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator = spec.add_actuator()
        actuator.name = f"motor_{name}"
        actuator.target = name
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        options: dict[str, Any] = {
            "motorconst": [constant[k] / gear[k]] * 2,
            "resistance": float(actuators.resistance[k]),
            "inductance": [float(actuators.inductance[k]), 0.0],
        }
        if effects.cogging is not None:
            c = effects.cogging
            options["cogging"] = [float(c.amplitude[k]), float(c.poles[k]), float(c.phase[k])]
        if effects.thermal is not None:
            t = effects.thermal
            options["thermal"] = [
                float(t.resistance[k] / scale[k] ** 2),
                float(t.capacitance[k] * scale[k] ** 2),
                0.0,
                float(t.coefficient[k]),
                float(t.reference),
                float(t.ambient),
            ]
        if effects.lugre is not None:
            f = effects.lugre
            options["lugre"] = [
                float(f.stiffness[k]),
                float(f.damping[k]),
                float(f.coulomb[k]),
                float(f.static[k]),
                float(f.stribeck[k]),
            ]
        error = actuator.set_to_dcmotor(**options)
        if error:
            raise InvalidParameterError(f"actuators[{k}]", options, f"MuJoCo: {error}")
        actuator.gear = [float(gear[k]), 0, 0, 0, 0, 0]
        if effects.armature is not None:
            actuator.armature = float(effects.armature[k])
    if contacts:
        _exclude_pairs(spec, arm, ignored_pairs)
        for geom in spec.geoms:
            geom.solref = [CONTACT_TIMECONST, 1.0]
            geom.solimp = list(CONTACT_IMPEDANCE)
    try:
        model = spec.compile()
    except ValueError as error:
        raise UnsupportedChainError(f"MuJoCo cannot compile the arm: {error}") from None
    qpos = np.array([model.joint(name).qposadr[0] for name in arm.joint_names], dtype=int)
    dof = np.array([model.joint(name).dofadr[0] for name in arm.joint_names], dtype=int)
    current = np.array(
        [
            model.actuator_actadr[model.actuator(f"motor_{name}").id]
            + model.actuator_actnum[model.actuator(f"motor_{name}").id]
            - 1
            for name in arm.joint_names
        ],
        dtype=int,
    )
    if model.nv != n or model.nu != n:
        raise UnsupportedChainError(
            f"MuJoCo's model has {model.nv} degrees of freedom and {model.nu} motors; the arm "
            f"has n = {n} joints {list(arm.joint_names)}"
        )
    return MuJoCoModel(
        model=model,
        qpos=qpos,
        dof=dof,
        current=current,
        current_scale=scale,
        stripped_effort_limits=stripped,
        contact_pairs=_contact_pairs(model) if contacts else 0,
        geom_links=tuple(_geom_link(model, g) for g in range(model.ngeom)),
        effects=effects,
    )


def _geom_link(model: Any, geom: int) -> str:
    """The URDF link of a geom: from its name (:func:`_prepared_urdf`), else its body's."""
    name = str(model.geom(geom).name)
    if GEOM_NAME_SEPARATOR in name:
        return name.rsplit(GEOM_NAME_SEPARATOR, 1)[0]
    return str(model.body(int(model.geom_bodyid[geom])).name)


def _moving_parent(body: Any, moving: set[str]) -> str:
    """The nearest ancestor of ``body`` with a moving joint, or ``world`` (after merging)."""
    parent = body.parent
    while parent.name != "world" and not any(j.name in moving for j in parent.joints):
        parent = parent.parent
    return str(parent.name)


def _exclude_pairs(spec: Any, arm: ArmModel, ignored_pairs: tuple[tuple[str, str], ...]) -> None:
    """Exclude adjacent bodies (a moving body and its moving parent) and ``ignored_pairs``.

    MuJoCo never collides geoms of one body (the fixed links merged into it) and its parent
    filter leaves out a body and its parent; the explicit ``exclude`` also covers the bodies
    hanging from the world, which that filter does not.
    """
    moving = set(arm.joint_names)
    body_of_joint = {0: "world"}
    excluded: set[frozenset[str]] = set()
    for joint in spec.joints:
        if joint.name not in moving:
            continue
        body = joint.parent
        body_of_joint[arm.joint_names.index(joint.name) + 1] = str(body.name)
        parent = _moving_parent(body, moving)
        excluded.add(frozenset((parent, str(body.name))))
        spec.add_exclude(bodyname1=parent, bodyname2=body.name)
    link_joint = {
        frame.name: int(frame.parentJoint)
        for frame in arm.pinocchio_model.frames
        if frame.name != "universe"
    }
    for first, second in ignored_pairs:
        a = body_of_joint.get(link_joint.get(first, -1))
        b = body_of_joint.get(link_joint.get(second, -1))
        if a is not None and b is not None and a != b and frozenset((a, b)) not in excluded:
            spec.add_exclude(bodyname1=a, bodyname2=b)
            excluded.add(frozenset((a, b)))


def _contact_pairs(model: Any) -> int:
    """The geom pairs of different, non-adjacent, non-excluded bodies that may collide."""
    excluded = {int(signature) for signature in model.exclude_signature}
    colliding = [
        g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]
    ]
    count = 0
    for i, first in enumerate(colliding):
        for second in colliding[i + 1 :]:
            a, b = int(model.geom_bodyid[first]), int(model.geom_bodyid[second])
            if a == b or model.body_parentid[a] == b or model.body_parentid[b] == a:
                continue
            low, high = min(a, b), max(a, b)
            if (low << 16) + high in excluded:
                continue
            count += 1
    return count
