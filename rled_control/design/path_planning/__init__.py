r"""A joint path planned on the believed model before the run: the moving set-point's path.

:func:`plan_path` finds a goal configuration where the *believed* tip
:math:`h(q, \hat\theta_J(0))` is at X_d (inside the joint limits, outside the barrier's zones
by a margin, free of self-collision; several IK branches, the best by a stated rule), a joint
path to it (the straight line where it is free, else OMPL's RRT-Connect with a self-collision
validity checker on coal), and times it under per-joint velocity, acceleration and jerk limits
(ruckig), as the :class:`~rled_control.controllers.parts.reference_path.JointTrajectory` the
law's moving set-point follows (:class:`~rled_control.controllers.parts.reference_path.
ReferencePath`). It refuses, with the reason and what blocked it, what it cannot plan
(:class:`~rled_control.errors.PathPlanningError`,
:class:`~rled_control.errors.StartInCollisionError`).

One concept per module: :mod:`.limits` (the joint box, the rate limits and their default
rule), :mod:`.validity` (valid configurations and motions), :mod:`.goal` (the IK goal),
:mod:`.joint_path` (straight or RRT-Connect), :mod:`.timing` (ruckig and the knots),
:mod:`.result` (:class:`PlannedPath`) and :mod:`.planner` (:func:`plan_path`).

Example::

    from rled_control import ArmModel
    from rled_control.design.path_planning import plan_path
    from rled_control.kinematics import KinematicRegressor

    arm = ArmModel.from_example_robot_data("panda", "panda_hand_tcp")
    regressor = KinematicRegressor(arm)
    theta = regressor.theta_nominal  # θ̂_J(0), the controller's initial estimate
    q0 = [0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]
    plan = plan_path(arm, regressor, theta, q0, [0.4, -0.3, 0.5], seed=0)
    plan.kind, plan.end_time, plan.goal_residual  # "straight" or "planned", T* [s], [m]
    q_p, qd_p = plan.trajectory.evaluate(1.0)  # the path at τ = 1 s
    text = yaml.safe_dump(plan.to_dict())  # PlannedPath.from_dict reads it back
"""

from rled_control.design.path_planning.limits import (
    LIMIT_MARGIN,
    JointBox,
    PathLimits,
    default_path_limits,
    joint_box,
)
from rled_control.design.path_planning.planner import GOAL_TOLERANCE, PLANNING_BUDGET, plan_path
from rled_control.design.path_planning.result import PATH_KINDS, PlannedPath

__all__ = [
    "GOAL_TOLERANCE",
    "LIMIT_MARGIN",
    "PATH_KINDS",
    "PLANNING_BUDGET",
    "JointBox",
    "PathLimits",
    "PlannedPath",
    "default_path_limits",
    "joint_box",
    "plan_path",
]
