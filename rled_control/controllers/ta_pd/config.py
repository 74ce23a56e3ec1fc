r"""The oracle ``ta_pd`` in a scenario: its section, resolution, rule and registration.

``controller: {type: ta_pd, ...}``
(:class:`~rled_control.controllers.ta_pd.law.TakegakiArimotoPD`: Takegaki & Arimoto's
transposed-Jacobian PD with gravity compensation [18], with the **exact** J, g and K_N, then a
PI current loop). It is the one registered type that **reads the true model**
(``reads_true_model``): :class:`~rled_control.config.registry.ControllerInputs` gives it
the true plant.

.. code-block:: yaml

    controller:
      type: ta_pd
      gains: {K_p: 616.7, K_d: 83.33}   # [N/m] per task axis, [N·m·s/rad] per joint
      current_loop: {bandwidth: [124.0, 124.8]}  # [1/s]
      estimates: {L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0]}
      saturation: {name: tanh}  # or null: the plain −Jᵀ K_p e
      limit_avoidance: null     # or {width, strength}: the barrier of SP-ID's extension

**Rule from an SP-ID scenario** (:func:`from_spid`): the oracle gets SP-ID's proportional
and derivative action, as SP-ID applies them quasi-statically. With v ≈ y/Λ, SP-ID's step 1
is the torque :math:`-k_p J^T s - D y - K_I\int y`, :math:`D = K_v/\Lambda`,
:math:`y = \dot q + \alpha J^T s`; its velocity loop drives :math:`\dot q \to -(\alpha I +
k_p D^{-1}) J^T s`, so the task error decays at the rates of :math:`J(\alpha I + k_p
D^{-1})J^T`. The oracle's quasi-static rates are those of :math:`K_p J K_d^{-1} J^T`; it gets
the same damping and the stiffness that gives its weakest task direction at the goal q* (the
true inverse kinematics of X_d seeded at q(0)) the same rate:

.. math::

    K_d = K_v / \Lambda, \qquad
    K_p = \frac{\lambda_{\min}\left[J (\alpha I + k_p D^{-1}) J^T\right]}
               {\lambda_{\min}\left[J D^{-1} J^T\right]}\Bigg|_{q^*}

(with a scalar D this is :math:`K_p = k_p + \alpha D`, SP-ID's proportional action exactly;
the paper's gains give 616.7 N/m and 83.3 N·m·s/rad). What the oracle does not get is SP-ID's
integral: it has no need of one (exact gravity compensation), and the difference in the
comparison is what the integral, the filter and the estimates do. The saturated function and
the joint-limit barrier are SP-ID's; the PI loop is at SP-ID's current-loop bandwidth on the
same L̂, R̂, K̂_E (:func:`rled_control.controllers.current_loop_config.current_loop_from_spid`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from rled_control.arm.ik import inverse_kinematics
from rled_control.config.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
)
from rled_control.config.values import ConfigSection, PositiveVector
from rled_control.controllers.current_loop_config import (
    ActuatorEstimatesConfig,
    CurrentLoopConfig,
    actuator_estimates_from_spid,
    current_loop_from_spid,
    joint_values,
    resolve_current_loop,
)
from rled_control.controllers.parts.current_loop import PICurrentLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.spid.config import (
    LimitAvoidanceConfig,
    SaturationConfig,
    resolve_limit_avoidance,
    resolve_saturation,
    spid_parts,
)
from rled_control.controllers.ta_pd.law import TakegakiArimotoGains, TakegakiArimotoPD
from rled_control.errors import ConfigError, InvalidParameterError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = ["TA_PD", "TakegakiArimotoConfig", "TakegakiArimotoGainsConfig", "oracle_gains"]


class TakegakiArimotoGainsConfig(ConfigSection):
    """The PD gains of [18].

    Attributes:
        K_p: task stiffness, a number for every task axis or one per axis.  # [N/m]
        K_d: joint damping, a number for every joint or one per joint.  # [N·m·s/rad]
    """

    K_p: PositiveVector  # [N/m]
    K_d: PositiveVector  # [N·m·s/rad]


class TakegakiArimotoConfig(ControllerConfig):
    """``controller: {type: ta_pd, ...}`` (the oracle: it reads the true model).

    Attributes:
        type: ``"ta_pd"``.
        gains: K_p, K_d.
        current_loop: the PI loop's bandwidth.
        estimates: the loop's L̂, R̂, K̂_E.
        saturation: s(e) in place of e (tanh by default, SP-ID's), or ``None`` for the plain
            PD.
        limit_avoidance: the joint-limit barrier (an extension: its gradient, times the
            stiffness, joins the task pull), or ``None``.
    """

    type: Literal["ta_pd"] = "ta_pd"
    gains: TakegakiArimotoGainsConfig
    current_loop: CurrentLoopConfig
    estimates: ActuatorEstimatesConfig
    saturation: SaturationConfig | None = SaturationConfig()
    limit_avoidance: LimitAvoidanceConfig | None = None


@dataclass(frozen=True, eq=False)
class TakegakiArimotoSettings:
    """The oracle's resolved settings.

    Attributes:
        gains: K_p (m,) and K_d (n,).
        current_loop: the tuned PI loop.
        saturation: s(e), or ``None`` (plain e).
        limit_avoidance: the barrier, or ``None``.
    """

    gains: TakegakiArimotoGains
    current_loop: PICurrentLoop
    saturation: SaturationFunction | None
    limit_avoidance: LimitAvoidance | None = None


def build_ta_pd(settings: TakegakiArimotoSettings, inputs: ControllerInputs) -> TakegakiArimotoPD:
    """A fresh oracle, built from the true plant the registry gives it.

    Raises:
        InvalidParameterError: the inputs carry no plant (the type must read the true model).
    """
    if inputs.plant is None:
        raise InvalidParameterError(
            "inputs.plant", None, "ta_pd reads the true model: it needs the plant"
        )
    return TakegakiArimotoPD(
        inputs.plant,
        inputs.target,
        settings.gains,
        settings.current_loop,
        saturation=settings.saturation,
        limit_avoidance=settings.limit_avoidance,
    )


def resolve_ta_pd(
    section: TakegakiArimotoConfig, context: ResolutionContext
) -> TakegakiArimotoSettings:
    """The section checked against the arm as :class:`TakegakiArimotoSettings`.

    Raises:
        ConfigError: a wrong length (``gains.K_p`` one per task axis, ``gains.K_d`` one per
            joint), an unknown saturation function.
    """
    arm = context.arm
    axes = f"one per task axis '{arm.task_axes}'"
    gains = TakegakiArimotoGains(
        K_p=context.vector("gains.K_p", section.gains.K_p, arm.m, axes),
        K_d=context.joint_vector("gains.K_d", section.gains.K_d),
    )
    settings = TakegakiArimotoSettings(
        gains=gains,
        current_loop=resolve_current_loop(section.current_loop, section.estimates, context),
        saturation=None
        if section.saturation is None
        else resolve_saturation(section.saturation, context),
        limit_avoidance=resolve_limit_avoidance(section.limit_avoidance, context),
    )
    try:
        build_ta_pd(settings, context.inputs())  # the controller's own checks
    except InvalidParameterError as error:
        raise context.fail("", str(error)) from None
    return settings


def oracle_gains(
    jacobian: np.ndarray, alpha: float, k_p: float, damping: np.ndarray
) -> TakegakiArimotoGains:
    r"""The rule of the module docstring: K_d = D and K_p matching SP-ID's weakest rate at q*.

    Args:
        jacobian: the true J(q*) (m, n). [m/rad]
        alpha: SP-ID's α.
        k_p: SP-ID's k_p.
        damping: D = K_v / Λ (n,). [N·m·s/rad]
    """
    inverse = 1.0 / np.asarray(damping, dtype=float)
    spid_rates = jacobian @ ((alpha + k_p * inverse)[:, None] * jacobian.T)
    oracle_rates = jacobian @ (inverse[:, None] * jacobian.T)
    stiffness = float(np.linalg.eigvalsh(spid_rates)[0] / np.linalg.eigvalsh(oracle_rates)[0])
    return TakegakiArimotoGains(K_p=np.array(stiffness), K_d=np.asarray(damping, dtype=float))


def from_spid(resolved: ResolvedScenario) -> TakegakiArimotoConfig:
    """The oracle with SP-ID's damping and matched stiffness (module docstring).

    Raises:
        ConfigError: the target's inverse kinematics fails, or J(q*) is singular.
    """
    spid, settings = spid_parts(resolved)
    goal = inverse_kinematics(resolved.arm, resolved.target, seed=resolved.q0)
    jacobian = resolved.arm.jacobian(goal.q)
    if not goal.converged or np.linalg.svd(jacobian, compute_uv=False)[-1] < 1e-9:
        raise ConfigError("target", "no regular goal configuration for the oracle's K_p rule")
    gains = settings.gains
    damping = np.asarray(gains.K_v, dtype=float) / np.asarray(gains.Lambda, dtype=float)
    derived = oracle_gains(jacobian, float(gains.alpha), float(gains.k_p), damping)
    return TakegakiArimotoConfig(
        gains=TakegakiArimotoGainsConfig(
            K_p=float(derived.K_p), K_d=joint_values(np.asarray(derived.K_d))
        ),
        current_loop=current_loop_from_spid(settings),
        estimates=actuator_estimates_from_spid(settings),
        saturation=spid.saturation,
        limit_avoidance=spid.limit_avoidance,
    )


#: The oracle, ``type: ta_pd`` (registered by :mod:`rled_control.controllers`); the only
#: built-in type that reads the true model.
TA_PD: ControllerType[TakegakiArimotoConfig, TakegakiArimotoSettings] = ControllerType(
    name="ta_pd",
    summary=(
        "ORACLE (reads the true model): Takegaki & Arimoto's task-space PD [18] with the "
        "exact J, g, K_N, then a PI current loop"
    ),
    section=TakegakiArimotoConfig,
    resolve=resolve_ta_pd,
    build=build_ta_pd,
    reads_true_model=True,
    from_spid=from_spid,
    compared=True,
)
