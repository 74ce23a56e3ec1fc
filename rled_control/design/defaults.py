r"""Default motors, damping, SP-ID gains, saturation and barrier for any arm and target.

The rules read the nominal model the user loads (its inertias, gravity and joint limits) and
what the controller's designer has: the believed kinematics :math:`\hat h(q, \hat\theta_J)`,
:math:`\hat J` (the regressor at the initial estimate), the motor estimates
:math:`\hat L, \hat R, \hat K_E, \hat K_N`, the start and the target. They never read the
plant's true motors or true link lengths. They are *rules*, not numbers: a 2-link arm, a UR10
and a Panda get their gains from the same constants.

This module gathers their public names in one place (``from rled_control.design.defaults
import default_gains`` keeps working); each rule lives, with the analysis behind it, in its
own module:

* :mod:`~rled_control.design.workspace` — the seeded workspace sample and the bounds of the
  nominal model over it (:func:`arm_bounds`, :func:`check_tip_moves`);
* :mod:`~rled_control.design.motors` — the true motors and damping of an arm whose URDF gives
  none (:func:`default_actuators`, :func:`default_damping`);
* :mod:`~rled_control.design.spid_rules` — the SP-ID gains (:func:`default_gains`): where the
  rules look (the believed flow and goal), the choice of α, the predicted settling time, the
  adaptation rates;
* :mod:`~rled_control.design.loop_gains` — the loops for a given α (D, Λ, K_v, K_I, k_p) and
  why diagonal gains limit them;
* :mod:`~rled_control.design.loop_model` — the linear design model
  (:func:`mechanical_loop_modes`, :func:`scalar_loop_roots`);
* :mod:`~rled_control.design.reference_limits` — the saturation threshold γ and the joint-limit
  barrier (:func:`default_limit_avoidance`);
* :mod:`~rled_control.design.composite` — Γ of the composite kinematic term
  (:func:`composite_gain`).

What this does and does not give is measured by ``benchmarks/bench_generalization.py``
(table in ``benchmarks/README.md``).
"""

from __future__ import annotations

from rled_control.design.composite import (
    COMPOSITE_RATE_RATIO,
    CompositeGain,
    PositionRegressorLike,
    composite_gain,
)
from rled_control.design.loop_gains import (
    CURRENT_GAIN_RATIO,
    CURRENT_STEP_FRACTION,
    FASTEST_OUTER_RATE,
    FILTER_RATIO,
    GRAVITY_STIFFNESS_MARGIN,
    INTEGRAL_RATE,
    JOINT_FILTER_RATIO,
    LEAST_DAMPING,
    OUTER_RATE_RATIO,
    TASK_STIFFNESS_RATIO,
    TORQUE_STEP_RATIO,
    VELOCITY_CAP,
    VELOCITY_RATIO,
)
from rled_control.design.loop_model import mechanical_loop_modes, scalar_loop_roots
from rled_control.design.motors import (
    DAMPING_PER_INERTIA,
    ELECTRICAL_TIME_CONSTANT,
    MINIMUM_TORQUE,
    NOMINAL_ACCELERATION,
    RATED_CURRENT,
    RATED_SPEED,
    RESISTANCE,
    SUPPLY_MARGIN,
    default_actuators,
    default_damping,
)
from rled_control.design.reference_limits import (
    BARRIER_STRENGTH_RATIO,
    BARRIER_WIDTH_MAX,
    BARRIER_WIDTH_RATIO,
    FLOW_LIMIT_MARGIN,
    NOMINAL_JOINT_SPEED,
    PRISMATIC_BARRIER_WIDTH_RATIO,
    PRISMATIC_JOINT_SPEED,
    SATURATION_KNEE,
    default_limit_avoidance,
)
from rled_control.design.spid_rules import (
    ACTUATOR_RATE_RATIO,
    KINEMATIC_RATE,
    SETTLING_TOLERANCE,
    TORQUE_CONSTANT_RATE_RATIO,
    DefaultGains,
    believed_goal,
    default_gains,
)
from rled_control.design.workspace import (
    GRAVITY_STEP,
    SAMPLE_COUNT,
    STATIONARY_TIP,
    ArmBounds,
    arm_bounds,
    check_tip_moves,
    gravity_torque_bound,
    joint_inertia_bound,
    workspace_sample,
)

__all__ = [
    "ACTUATOR_RATE_RATIO",
    "BARRIER_STRENGTH_RATIO",
    "BARRIER_WIDTH_MAX",
    "BARRIER_WIDTH_RATIO",
    "COMPOSITE_RATE_RATIO",
    "CURRENT_GAIN_RATIO",
    "CURRENT_STEP_FRACTION",
    "DAMPING_PER_INERTIA",
    "ELECTRICAL_TIME_CONSTANT",
    "FASTEST_OUTER_RATE",
    "FILTER_RATIO",
    "FLOW_LIMIT_MARGIN",
    "GRAVITY_STEP",
    "GRAVITY_STIFFNESS_MARGIN",
    "INTEGRAL_RATE",
    "JOINT_FILTER_RATIO",
    "KINEMATIC_RATE",
    "LEAST_DAMPING",
    "MINIMUM_TORQUE",
    "NOMINAL_ACCELERATION",
    "NOMINAL_JOINT_SPEED",
    "OUTER_RATE_RATIO",
    "PRISMATIC_BARRIER_WIDTH_RATIO",
    "PRISMATIC_JOINT_SPEED",
    "RATED_CURRENT",
    "RATED_SPEED",
    "RESISTANCE",
    "SAMPLE_COUNT",
    "SATURATION_KNEE",
    "SETTLING_TOLERANCE",
    "STATIONARY_TIP",
    "SUPPLY_MARGIN",
    "TASK_STIFFNESS_RATIO",
    "TORQUE_CONSTANT_RATE_RATIO",
    "TORQUE_STEP_RATIO",
    "VELOCITY_CAP",
    "VELOCITY_RATIO",
    "ArmBounds",
    "CompositeGain",
    "DefaultGains",
    "PositionRegressorLike",
    "arm_bounds",
    "believed_goal",
    "check_tip_moves",
    "composite_gain",
    "default_actuators",
    "default_damping",
    "default_gains",
    "default_limit_avoidance",
    "gravity_torque_bound",
    "joint_inertia_bound",
    "mechanical_loop_modes",
    "scalar_loop_roots",
    "workspace_sample",
]
