r"""The adaptive-Jacobian cascade in a scenario: its section, resolution, rule and registration.

``controller: {type: adaptive_jacobian_cascade, ...}``
(:class:`~rled_control.controllers.adaptive_jacobian_cascade.law.AdaptiveJacobianCascade`: the
paper's step 1 with its adaptation, (9)-(15), then a PI current loop):

.. code-block:: yaml

    controller:
      type: adaptive_jacobian_cascade
      gains: {k_p: 200.0, K_v: 1000.0, K_I: 260.0, Lambda: 12.0, alpha: 5.0,
              L_1: 1.0, L_2: 1.0}
      current_loop: {bandwidth: [124.0, 124.8]}  # [1/s]
      estimates: {theta_J: {joint2.x: 0.5, ...}, K_N_hat: [15.0, 12.0],
                  L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0]}
      bounds: {theta_J_min: {...}, theta_J_max: {...}, theta_K_min: 0.001}
      saturation: {name: tanh}
      limit_avoidance: null

**Rule from an SP-ID scenario** (:func:`from_spid`, what ``rled-control compare`` runs): the
same step 1 (SP-ID's k_p, K_v, K_I, Λ, α, L_1, L_2, Γ, saturation, barrier, bounds and initial
θ̂_J, θ̂_K), so the two differ only in the voltage law; the PI loop at SP-ID's current-loop
bandwidth ω_c = (R̂ + K_D)/L̂ on the same initial L̂, R̂, K̂_E
(:func:`rled_control.controllers.current_loop_config.current_loop_from_spid`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from pydantic import Field, model_validator

from rled_control.config.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
)
from rled_control.config.values import (
    ConfigSection,
    NonNegativeVector,
    ParameterVector,
    PositiveReal,
    PositiveVector,
)
from rled_control.controllers.adaptive_jacobian_cascade.law import AdaptiveJacobianCascade
from rled_control.controllers.current_loop_config import (
    ActuatorEstimatesConfig,
    CurrentLoopConfig,
    actuator_estimates_from_spid,
    current_loop_from_spid,
    joint_values,
    resolve_current_loop,
)
from rled_control.controllers.desired_current.law import DesiredCurrentGains
from rled_control.controllers.parts.current_loop import PICurrentLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.spid.config import (
    BoundsConfig,
    LimitAvoidanceConfig,
    SaturationConfig,
    SPIDSettings,
    bounds_error,
    check_gains,
    resolve_gains,
    resolve_limit_avoidance,
    resolve_saturation,
    spid_parts,
)
from rled_control.controllers.spid.law import SPIDBounds
from rled_control.errors import InvalidParameterError, OutsideBoundsError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = [
    "ADAPTIVE_JACOBIAN_CASCADE",
    "AdaptiveJacobianCascadeConfig",
    "AdaptiveStepOneGainsConfig",
    "CascadeEstimatesConfig",
    "CascadeSettings",
    "StepOneGainsConfig",
    "step_one_gains_from_spid",
]


class StepOneGainsConfig(ConfigSection):
    r"""The step-1 gains without adaptation, (9)-(11).

    Attributes:
        k_p: :math:`K_p = k_p I` (eq. 9).
        K_v: :math:`K_v` (eq. 9).
        K_I: :math:`K_I` (eq. 9); > 0 unless ``allow_zero_integral``.
        Lambda: :math:`\Lambda` (eq. 10).  # [1/s]
        alpha: :math:`\alpha` (eqs. 10-11).
        allow_zero_integral: permit K_I = 0 (the integrator off).
    """

    k_p: PositiveReal
    K_v: PositiveVector
    K_I: NonNegativeVector
    Lambda: PositiveVector  # [1/s]
    alpha: PositiveReal
    allow_zero_integral: bool = False

    @model_validator(mode="after")
    def _valid_gains(self) -> StepOneGainsConfig:
        check_gains(self.to_gains, self.allow_zero_integral)
        return self

    def to_gains(self) -> DesiredCurrentGains:
        """The :class:`DesiredCurrentGains` (vector gains as given)."""
        values = {name: getattr(self, name) for name in type(self).model_fields}
        for name, value in values.items():
            if isinstance(value, tuple):
                values[name] = np.array(value, dtype=float)
        return DesiredCurrentGains(**values)


class AdaptiveStepOneGainsConfig(StepOneGainsConfig):
    r"""The step-1 gains with the adaptation gains of (12)-(13).

    Attributes:
        L_1: :math:`L_1`, one value per kinematic parameter (eq. 12).
        L_2: :math:`L_2` (eq. 13).
        Gamma: :math:`\Gamma \succeq 0`, the composite kinematic term (an extension,
            DESIGN.md section 5), a number or one value per task axis; 0 (the default) is
            law (12) exactly.
    """

    L_1: PositiveVector
    L_2: PositiveVector
    Gamma: NonNegativeVector = 0.0


class CascadeEstimatesConfig(ActuatorEstimatesConfig):
    r"""The initial estimates of a step-1 cascade: θ̂_J, θ̂_K, and L̂, R̂, K̂_E for its loop.

    Attributes:
        theta_J: :math:`\hat\theta_J(0)`, a list in the regressor's order or
            ``{name: value}``.  # [m]
        K_N_hat: :math:`\hat\theta_K(0)`, diagonal of :math:`\hat K_N` in :math:`I_d`
            (eq. 9), code ``theta_K``.  # [N·m/A]
    """

    theta_J: ParameterVector  # [m]
    K_N_hat: PositiveVector  # [N·m/A]


class AdaptiveJacobianCascadeConfig(ControllerConfig):
    """``controller: {type: adaptive_jacobian_cascade, ...}``.

    Attributes:
        type: ``"adaptive_jacobian_cascade"``.
        gains: the step-1 gains with L_1, L_2.
        current_loop: the PI loop's bandwidth.
        estimates: θ̂_J(0), θ̂_K(0) and the loop's L̂, R̂, K̂_E.
        bounds: the projection bounds (14)-(15).
        saturation: s(e) (tanh by default).
        limit_avoidance: the joint-limit barrier (an extension), or ``None``.
    """

    type: Literal["adaptive_jacobian_cascade"] = "adaptive_jacobian_cascade"
    gains: AdaptiveStepOneGainsConfig
    current_loop: CurrentLoopConfig
    estimates: CascadeEstimatesConfig
    bounds: BoundsConfig
    saturation: SaturationConfig = Field(default_factory=SaturationConfig)
    limit_avoidance: LimitAvoidanceConfig | None = None


@dataclass(frozen=True, eq=False)
class CascadeSettings:
    """A step-1 cascade's resolved settings.

    Attributes:
        gains: the step-1 gains, sized.
        theta_J: θ̂_J(0) (l,). [m]
        theta_K: θ̂_K(0) (n,). [N·m/A]
        bounds: the projection bounds (``None`` for the frozen law).
        current_loop: the tuned PI loop.
        saturation: s(e).
        limit_avoidance: the barrier, or ``None``.
    """

    gains: DesiredCurrentGains
    theta_J: np.ndarray
    theta_K: np.ndarray
    bounds: SPIDBounds | None
    current_loop: PICurrentLoop
    saturation: SaturationFunction
    limit_avoidance: LimitAvoidance | None = None


def resolve_step_one(section: Any, context: ResolutionContext) -> dict[str, Any]:
    """The parts of a step-1 cascade's section both cascades share, checked and sized."""
    est = section.estimates
    return {
        "gains": DesiredCurrentGains(**resolve_gains(section.gains, context)),
        "theta_J": context.parameters("estimates.theta_J", est.theta_J),
        "theta_K": context.joint_vector("estimates.K_N_hat", est.K_N_hat),
        "current_loop": resolve_current_loop(section.current_loop, est, context),
        "saturation": resolve_saturation(section.saturation, context),
        "limit_avoidance": resolve_limit_avoidance(section.limit_avoidance, context),
    }


def build_adaptive_cascade(
    settings: CascadeSettings, inputs: ControllerInputs
) -> AdaptiveJacobianCascade:
    """A fresh adaptive cascade; it sees the regressor and the target only."""
    if settings.bounds is None:
        raise InvalidParameterError("bounds", None, "the adaptive cascade needs its bounds")
    return AdaptiveJacobianCascade(
        inputs.regressor,
        inputs.target,
        settings.gains,
        settings.theta_J,
        settings.theta_K,
        settings.bounds,
        settings.current_loop,
        saturation=settings.saturation,
        limit_avoidance=settings.limit_avoidance,
    )


def resolve_adaptive_cascade(
    section: AdaptiveJacobianCascadeConfig, context: ResolutionContext
) -> CascadeSettings:
    """The section checked against the arm as :class:`CascadeSettings`.

    Raises:
        ConfigError: a wrong length, an unknown parameter, bounds that do not contain the
            initial estimates, an unknown saturation; the path is the section's.
    """
    shared = resolve_step_one(section, context)
    bounds_cfg = section.bounds
    try:
        settings = CascadeSettings(
            bounds=SPIDBounds(
                context.parameters("bounds.theta_J_min", bounds_cfg.theta_J_min),
                context.parameters("bounds.theta_J_max", bounds_cfg.theta_J_max),
                bounds_cfg.theta_K_min,
            ),
            **shared,
        )
        build_adaptive_cascade(settings, context.inputs())  # the controller's own checks
    except OutsideBoundsError as error:
        raise bounds_error(error, section, context) from None
    except InvalidParameterError as error:
        raise context.fail("", str(error)) from None
    return settings


def step_one_gains_from_spid(settings: SPIDSettings, adaptive: bool) -> dict[str, Any]:
    """SP-ID's step-1 gains as a gains section's values (the comparison's rule)."""
    gains = settings.gains
    values: dict[str, Any] = {
        "k_p": float(gains.k_p),
        "K_v": joint_values(np.asarray(gains.K_v)),
        "K_I": joint_values(np.asarray(gains.K_I)),
        "Lambda": joint_values(np.asarray(gains.Lambda)),
        "alpha": float(gains.alpha),
        "allow_zero_integral": bool(gains.allow_zero_integral),
    }
    if adaptive:
        values["L_1"] = joint_values(np.asarray(gains.L_1))
        values["L_2"] = joint_values(np.asarray(gains.L_2))
        values["Gamma"] = joint_values(np.asarray(gains.Gamma))
    return values


def cascade_estimates_from_spid(resolved: ResolvedScenario) -> CascadeEstimatesConfig:
    """SP-ID's initial θ̂_J, θ̂_K, L̂, R̂, K̂_E (θ̂_J by parameter name)."""
    settings = spid_parts(resolved)[1]
    names = tuple(resolved.regressor.names)
    actuators = actuator_estimates_from_spid(settings)
    return CascadeEstimatesConfig(
        theta_J=dict(zip(names, settings.estimates.theta_J.tolist(), strict=True)),
        K_N_hat=joint_values(settings.estimates.theta_K),
        **actuators.model_dump(),
    )


def from_spid(resolved: ResolvedScenario) -> AdaptiveJacobianCascadeConfig:
    """The cascade with SP-ID's step 1 and a PI loop at SP-ID's current bandwidth (module docs)."""
    spid, settings = spid_parts(resolved)
    return AdaptiveJacobianCascadeConfig(
        gains=AdaptiveStepOneGainsConfig(**step_one_gains_from_spid(settings, adaptive=True)),
        current_loop=current_loop_from_spid(settings),
        estimates=cascade_estimates_from_spid(resolved),
        bounds=spid.bounds,
        saturation=spid.saturation,
        limit_avoidance=spid.limit_avoidance,
    )


#: The adaptive cascade, ``type: adaptive_jacobian_cascade`` (registered by
#: :mod:`rled_control.controllers`).
ADAPTIVE_JACOBIAN_CASCADE: ControllerType[AdaptiveJacobianCascadeConfig, CascadeSettings] = (
    ControllerType(
        name="adaptive_jacobian_cascade",
        summary=(
            "the paper's step 1 with its adaptation, eqs. 9-15, then a PI current loop "
            "(the electrical dynamics ignored, as in [27], [28])"
        ),
        section=AdaptiveJacobianCascadeConfig,
        resolve=resolve_adaptive_cascade,
        build=build_adaptive_cascade,
        from_spid=from_spid,
        compared=True,
    )
)
