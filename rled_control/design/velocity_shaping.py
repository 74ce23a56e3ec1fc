r"""The rules for the metric-shaped velocity reference (DESIGN.md section 13) on any arm.

:func:`velocity_shaping_section` gives the ``velocity_shaping`` section of an SP-ID scenario
(:mod:`rled_control.controllers.spid.shaping_section`) from the believed model:

* **scale** c = σ_max(Ĵ(q*, θ̂_J(0)))², q* the planned goal configuration (the reference path's
  ``goal`` note) or, without a path, the start: a constant of the law, so that at ν = 1 the
  strongest task direction at the goal keeps the rate of the paper's law and the weaker ones
  are raised toward it;
* **damping** λ = :data:`DAMPING_RATIO` · σ_max: the weakest direction's gain is raised at most
  1/DAMPING_RATIO² times (the damped least-squares cap near a singularity);
* **nu** :data:`NU` (the full blend), **metric_gain** :data:`METRIC_GAIN` (a joint at its limit,
  δ = ρ, is moved 1/(1 + c_g) as much);
* **speed_limit** ω̄ = :data:`SPEED_RATIO` · ‖v‖₂, v the saturated reference speeds
  (:func:`~rled_control.design.reference_limits.joint_speeds`), or none when SPEED_RATIO is
  ``inf``.

Whether the section is on by default is decided by measurement (``benchmarks/
bench_velocity_shaping.py``; DESIGN.md section 13 gives the figures).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rled_control.arm.model import ArmModel
from rled_control.controllers.spid.shaping_section import VelocityShapingConfig
from rled_control.design.reference_limits import joint_speeds

__all__ = [
    "DAMPING_RATIO",
    "METRIC_GAIN",
    "NU",
    "SPEED_RATIO",
    "velocity_shaping_config",
    "velocity_shaping_section",
]

#: ν, the blend toward the damped task metric (0.5: ν = 1 stalled a UR5 run 1.2 m short on
#: the sample of bench_velocity_shaping.py, DESIGN.md section 13).
NU = 0.5
#: λ / σ_max(Ĵ(q*)).
DAMPING_RATIO = 0.1
#: c_g, the joint-limit weight of Ĝ.
METRIC_GAIN = 10.0
#: ω̄ / ‖joint_speeds‖₂ (inf: no governor).
SPEED_RATIO = 1.0


def velocity_shaping_section(
    arm: ArmModel,
    regressor: Any,
    theta_J: np.ndarray,  # noqa: N803 (paper symbol)
    goal: np.ndarray,
    *,
    nu: float = NU,
    speed_ratio: float = SPEED_RATIO,
    metric_gain: float = METRIC_GAIN,
    damping_ratio: float = DAMPING_RATIO,
) -> dict[str, Any]:
    """The ``velocity_shaping`` section by the module's rules (plain numbers for YAML).

    Args:
        arm: the arm (its joint kinds and velocity limits).
        regressor: the law's kinematic regressor (Ĵ of the believed chain).
        theta_J: θ̂_J(0), the believed lengths. [m]
        goal: q*, the planned goal configuration (or the start without a path).
        nu: ν.
        speed_ratio: ω̄ / ‖joint_speeds‖₂; ``inf``: no governor.
        metric_gain: c_g.
        damping_ratio: λ / σ_max.
    """
    J = np.asarray(regressor.jacobian(np.asarray(goal, dtype=float), theta_J), dtype=float)
    sigma = float(np.linalg.svd(J, compute_uv=False)[0])
    speed = speed_ratio * float(np.linalg.norm(joint_speeds(arm)))
    return {
        "nu": float(nu),
        "damping": damping_ratio * sigma,
        "scale": sigma * sigma,
        "metric_gain": float(metric_gain),
        "speed_limit": None if math.isinf(speed) else speed,
    }


def velocity_shaping_config(
    arm: ArmModel,
    regressor: Any,
    theta_J: np.ndarray,  # noqa: N803 (paper symbol)
    goal: np.ndarray,
) -> VelocityShapingConfig:
    """:func:`velocity_shaping_section` by the default rules, as the scenario's config section."""
    return VelocityShapingConfig.model_validate(
        velocity_shaping_section(arm, regressor, theta_J, goal)
    )
