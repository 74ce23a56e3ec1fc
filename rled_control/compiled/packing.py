"""The kernel's packed float layouts: the arm, the plant and SP-ID, declared once here.

:mod:`rled_control.compiled.describe` packs each run's floats by these declarations
(:meth:`~rled_control.compiled.layout.Layout.pack`), and the C++ header the kernel reads them
by (``layout.hpp``, :func:`kernel_header`) is generated from the same declarations when the
kernel is built. Every field is always present: a part the run does not have (the stops, a
voltage limit, the barrier) packs zeros behind its flag, so each field's offset depends on
(n, m, l) only, and on k, the reference path's knots, after the path's own fields (the last
of SP-ID's; k = 0 without a path: the knot fields are empty).

The SP-ID gains are laid out in the order of :class:`~rled_control.controllers.spid.law.SPIDGains`'
fields, each with the size :data:`SPID_GAIN_SIZES` gives it. A gain added to ``SPIDGains``
later has no size there: the kernel does not implement it, and
:func:`~rled_control.compiled.describe.describe_spid` refuses a controller with it.
"""

from __future__ import annotations

import re
from dataclasses import fields

from rled_control.compiled.layout import Field, Layout, generate_header
from rled_control.controllers.spid.law import SPIDGains

__all__ = [
    "ARM_FLOATS",
    "KERNEL_LAYOUTS",
    "PATH_FIELDS",
    "PLANT_FLOATS",
    "SHAPING_FIELDS",
    "SPID_FLOATS",
    "SPID_GAIN_SIZES",
    "kernel_header",
    "spid_floats",
]

#: The arm's Pinocchio model, field by field (joint by joint within a field), as
#: :func:`~rled_control.compiled.describe.describe_arm` packs it.
ARM_FLOATS = Layout(
    "ArmFloats",
    "the true arm's Pinocchio model (describe_arm)",
    (
        Field("gravity", "3", "the model's gravity, linear part [m/s^2]"),
        Field(
            "joint_rotation", "9*n", "each joint's placement in its parent, rotation (row-major)"
        ),
        Field("joint_translation", "3*n", "each joint's placement in its parent, translation [m]"),
        Field("joint_axis", "3*n", "each unaligned joint's axis (zeros for an aligned joint)"),
        Field("body_mass", "n", "each joint's body mass [kg]"),
        Field("body_lever", "3*n", "each body's centre of mass in its joint frame [m]"),
        Field(
            "body_inertia",
            "9*n",
            "each body's rotational inertia at its centre of mass (row-major) [kg m^2]",
        ),
        Field("armature", "n", "each joint's armature (rotor inertia) [kg m^2]"),
        Field("tip_rotation", "9", "the tip frame's placement in its parent joint, rotation"),
        Field("tip_translation", "3", "the tip frame's placement, translation [m]"),
    ),
)

#: The plant's motors, damping, stops and voltage limit (describe_plant).
PLANT_FLOATS = Layout(
    "PlantFloats",
    "the plant's motors, damping, stops and voltage limit (describe_plant)",
    (
        Field("torque_constant", "n", "K_N, the motors' torque constants [N m/A]"),
        Field("resistance", "n", "R, the armature resistances [Ohm]"),
        Field("back_emf", "n", "K_E, the back-EMF constants [V s/rad]"),
        Field("inverse_inductance", "n", "1/L, the inverse armature inductances [1/H]"),
        Field("damping_is_diagonal", "1", "1 when the damping matrix B is diagonal, else 0"),
        Field("damping", "n*n", "B, the viscous damping matrix (row-major) [N m s/rad]"),
        Field("stops_present", "1", "1 when the joints have hard stops, else 0 (zeros follow)"),
        Field("stop_lower", "n", "the stops' lower limits [rad or m]"),
        Field("stop_upper", "n", "the stops' upper limits [rad or m]"),
        Field("stop_stiffness", "n", "the stops' stiffness [N m/rad]"),
        Field("stop_damping", "n", "the stops' damping [N m s/rad]"),
        Field("voltage_limited", "1", "1 when the voltages are limited, else 0 (zeros follow)"),
        Field("voltage_limit", "n", "the armature voltage limits [V]"),
    ),
)

#: The size of each SP-ID gain the kernel implements; None: the gain only relaxes the
#: Python validation (nothing to pack). A gain of SPIDGains without an entry is not compiled.
SPID_GAIN_SIZES: dict[str, str | None] = {
    "k_p": "1",
    "K_v": "n",
    "K_I": "n",
    "Lambda": "n",
    "alpha": "1",
    "K_D": "n",
    "L_1": "l",
    "L_2": "n",
    "L_L": "n",
    "L_R": "n",
    "L_E": "n",
    "L_N": "n",
    "allow_zero_integral": None,
    "Gamma": "m",
}


def _gain_meanings() -> dict[str, str]:
    """Each gain's first docstring line (its ``Attributes:`` entry in SPIDGains)."""
    meanings: dict[str, str] = {}
    for match in re.finditer(r"^\s+(\w+): (.+)$", SPIDGains.__doc__ or "", re.MULTILINE):
        meanings.setdefault(match.group(1), match.group(2).strip())
    return meanings


#: The reference path of step 1 (ReferencePath, an extension; zeros and k = 0 knots without
#: one): its switches, the lengths it was planned on, and its cubic Hermite knots.
PATH_FIELDS = (
    Field("path_feed_forward", "1", "phi: 1 when y subtracts the path's rate q_p_dot, else 0"),
    Field("path_null_space_gain", "1", "k_N, the pull toward q_p in the null space of J (n > m)"),
    Field("path_theta_J", "l", "theta_p, the believed lengths the path was planned on [m]"),
    Field("path_times", "k", "the knot times t_k, from 0 to T* [s]"),
    Field("path_positions", "k*n", "the knot positions q_k (row-major, a row a knot) [rad or m]"),
    Field("path_velocities", "k*n", "the knot rates q_dot_k (row-major) [rad/s or m/s]"),
)


#: The velocity shaping of step 1 (VelocityShaping, an extension; zeros without one).
SHAPING_FIELDS = (
    Field("shaping_present", "1", "1 when y has the velocity shaping alpha p_S, else 0"),
    Field("shaping_nu", "1", "nu, the blend toward the damped task metric"),
    Field("shaping_damping", "1", "lambda, the damping of (A + lambda^2 I)"),
    Field("shaping_scale", "1", "c, the fixed scale of A (1 without a shaping)"),
    Field("shaping_metric_gain", "1", "c_g, the joint-limit weight of the metric G"),
    Field("shaping_inverse_speed_limit", "1", "1/omega_bar of the governor (0: none) [s/rad]"),
)


def spid_floats() -> Layout:
    """The SP-ID floats' layout: saturation, gains, bounds, target, barrier, shaping, path.

    The gains are in SPIDGains' order, the reference path's fields (:data:`PATH_FIELDS`) last.
    Built from :class:`SPIDGains`' fields each time it is called (module constant
    :data:`SPID_FLOATS`); the gains without a size in :data:`SPID_GAIN_SIZES` are left out.
    """
    meanings = _gain_meanings()
    gains = tuple(
        Field(item.name, size, f"the gain {item.name}: {meanings.get(item.name, 'SPIDGains')}")
        for item in fields(SPIDGains)
        if (size := SPID_GAIN_SIZES.get(item.name)) is not None
    )
    return Layout(
        "SPIDFloats",
        "the SP-ID controller's parameters (describe_spid)",
        (
            Field("saturation_gamma", "1", "the linear saturation's gamma (0 for tanh) [m]"),
            Field("saturation_knee", "1", "the linear saturation's knee, a fraction of gamma"),
            *gains,
            Field("theta_J_min", "l", "the kinematic estimates' lower bounds [m]"),
            Field("theta_J_max", "l", "the kinematic estimates' upper bounds [m]"),
            Field("theta_K_min", "1", "the torque-constant estimates' lower bound [N m/A]"),
            Field("target", "m", "X_d, the task-space target [m]"),
            Field("barrier_upper_edge", "n", "where the barrier's upper zone starts [rad or m]"),
            Field("barrier_lower_edge", "n", "where the barrier's lower zone starts [rad or m]"),
            Field("barrier_inverse_width", "n", "1/width of the barrier's zones (0: no barrier)"),
            Field("barrier_strength", "n", "the barrier's strength (0: no barrier)"),
            *SHAPING_FIELDS,
            *PATH_FIELDS,
        ),
    )


#: The SP-ID controller's floats (describe_spid).
SPID_FLOATS = spid_floats()
#: The layouts of the generated header, in its order.
KERNEL_LAYOUTS: tuple[Layout, ...] = (ARM_FLOATS, PLANT_FLOATS, SPID_FLOATS)


def kernel_header() -> str:
    """The text of ``layout.hpp``: the C++ spans of :data:`KERNEL_LAYOUTS`."""
    return generate_header(KERNEL_LAYOUTS)
