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
  on the same body or between adjacent bodies, and except the ``ignored_pairs``; with contacts
  off, no collision geometry is loaded at all (the rules, the geom names and the contact
  settings: :mod:`rled_control.plant.mujoco_contacts`).
* **Motor effects.** The unmodelled motor effects (cogging, thermal drift, LuGre friction,
  armature, gear ratio: :mod:`rled_control.plant.mujoco_effects`) are options of each joint's
  ``dcmotor``.

The names of those two modules are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np

from rled_control.errors import InvalidParameterError, RLEDControlError
from rled_control.plant.mujoco_contacts import (
    CONTACT_IMPEDANCE,
    CONTACT_TIMECONST,
    GEOM_NAME_SEPARATOR,
    _contact_pairs,
    _exclude_pairs,
    _geom_link,
)
from rled_control.plant.mujoco_effects import (
    AMBIENT_TEMPERATURE,
    COPPER_TEMPERATURE_COEFFICIENT,
    REFERENCE_TEMPERATURE,
    Cogging,
    LuGre,
    MotorEffects,
    Thermal,
)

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
            # as stiff as the contacts (MuJoCo's default limit gives way by tens of mrad under
            # a motor's stall torque on a light wrist joint)
            joint.solref_limit = [CONTACT_TIMECONST, 1.0]
            joint.solimp_limit = list(CONTACT_IMPEDANCE)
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
