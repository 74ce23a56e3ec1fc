r"""The SP-ID controller in a scenario: its section, its resolution, its registration.

``controller: {type: spid, ...}`` holds the sections of the paper's law
(:class:`~rled_control.controllers.spid.law.SPIDController`, eqs. 9-15 and 36-40):

.. code-block:: yaml

    controller:
      type: spid            # the default when a scenario names no type
      gains: {k_p: 200.0, K_v: 1000.0, K_I: 260.0, Lambda: 12.0, alpha: 5.0, K_D: 300.0,
              L_1: 1.0, L_2: 1.0, L_L: 3.0, L_R: 3.0, L_E: 3.0, L_N: 3.0,
              allow_zero_integral: false, Gamma: 0.0}
      estimates: {theta_J: {joint2.x: 0.5, ...}, L_hat: 2.5, R_hat: [10.0, 12.0],
                  K_E_hat: [15.0, 10.0], K_N_hat: [15.0, 12.0], K_N_prime_hat: null}
      bounds: {theta_J_min: {...}, theta_J_max: {...}, theta_K_min: 0.001}
      saturation: {name: tanh, params: {}}
      adapt: true

A scenario file may give ``gains``, ``estimates``, ``bounds`` and ``saturation`` at its top
level instead (the form before ``controller:``); :mod:`rled_control.scenario.loading` reads
that as ``controller: {type: spid, ...}`` and names errors by the keys the file used.

**One spelling per estimate.** The YAML keys of ``estimates`` are the paper's hat names; the
code, the controller state, the result, the summary and the figures use one symbol each
(:data:`ESTIMATE_SYMBOLS`):

=================  ==================  ========================================  ==========
YAML key           code / state        quantity                                  true value
=================  ==================  ========================================  ==========
``theta_J``        ``theta_J``         :math:`\hat\theta_J`, kinematic (eq. 12)  θ_J of the
                                                                                 URDF
``K_N_hat``        ``theta_K``         :math:`\hat\theta_K`, diag
                                       :math:`\hat K_N` in :math:`I_d` (eq. 13)  ``K_N``
``K_N_prime_hat``  ``theta_KN_prime``  :math:`\hat K'_N` in u (eq. 40)           ``K_N``
``L_hat``          ``theta_L``         :math:`\hat L` (eq. 37)                   ``L``
``R_hat``          ``theta_R``         :math:`\hat R` (eq. 38)                   ``R``
``K_E_hat``        ``theta_KE``        :math:`\hat K_E` (eq. 39)                 ``K_E``
=================  ==================  ========================================  ==========

The true motor constants are ``actuators: {L, R, K_E, K_N}`` in YAML and
:class:`~rled_control.plant.actuators.Actuators`' ``inductance``, ``resistance``, ``back_emf``,
``torque_constant`` in the code (:data:`rled_control.scenario.schema.ACTUATOR_FIELDS`).

The sections (``gains``, ``estimates``, ``bounds``, ``saturation``, ``limit_avoidance``) and
their resolution are in :mod:`rled_control.controllers.spid.sections` (re-exported here);
the optional ``reference_path`` (the moving set-point, an extension) in
:mod:`rled_control.controllers.spid.path_section`.
The domain objects own their rules and those functions map their errors to paths:
:class:`~rled_control.controllers.spid.law.SPIDGains` (signs, K_I = 0 only with
``allow_zero_integral``), :class:`~rled_control.controllers.spid.law.SPIDBounds` (each lower bound
below its upper one) and the controller itself (initial estimates inside their bounds).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

from pydantic import Field, SerializerFunctionWrapHandler, model_serializer

from rled_control.config.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
)
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.reference_path import ReferencePath
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
from rled_control.controllers.spid.law import (
    SPIDBounds,
    SPIDController,
    SPIDEstimates,
    SPIDGains,
)
from rled_control.controllers.spid.path_section import (
    ReferencePathConfig,
    resolve_reference_path,
)
from rled_control.controllers.spid.sections import (
    ESTIMATE_SYMBOLS,
    PER_PARAMETER_GAINS,
    PER_TASK_AXIS_GAINS,
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    LimitAvoidanceConfig,
    SaturationConfig,
    bounds_error,
    check_gains,
    resolve_gains,
    resolve_limit_avoidance,
    resolve_saturation,
)
from rled_control.controllers.spid.shaping_section import (
    VelocityShapingConfig,
    resolve_velocity_shaping,
)
from rled_control.errors import ConfigError, InvalidParameterError, OutsideBoundsError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = [
    "ESTIMATE_SYMBOLS",
    "PER_PARAMETER_GAINS",
    "PER_TASK_AXIS_GAINS",
    "SPID",
    "BoundsConfig",
    "EstimatesConfig",
    "GainsConfig",
    "LimitAvoidanceConfig",
    "ReferencePathConfig",
    "SPIDConfig",
    "SPIDSettings",
    "SaturationConfig",
    "bounds_error",
    "check_gains",
    "resolve_gains",
    "resolve_limit_avoidance",
    "resolve_saturation",
    "spid_parts",
]


class SPIDConfig(ControllerConfig):
    """``controller: {type: spid, ...}``: the SP-ID law's sections.

    Attributes:
        type: ``"spid"``.
        gains: the gains.
        estimates: the initial estimates.
        bounds: the projection bounds.
        saturation: the saturated function (tanh by default, the paper's).
        adapt: when false every adaptation rate is zero (the estimates stay at their
            initial values); true by default, the paper's law.
        limit_avoidance: the joint-limit barrier (an extension), or ``None`` (default): the
            paper's law exactly.
        torque_adaptation: ``paper`` (default), θ̂_K by (13); ``complete``, by (13c), the
            law whose Lyapunov argument has no missing term (an extension, DESIGN.md
            section 11; Python path only).
        reference_path: the moving set-point on a path planned on the believed model (an
            extension, :mod:`~rled_control.controllers.spid.path_section`; Python path only),
            or ``None`` (default, and then not written): X_d constant, the paper's law.
        velocity_shaping: the metric-shaped velocity reference (an extension,
            :mod:`~rled_control.controllers.spid.shaping_section`), or ``None`` (default, not
            written): the paper's y.
    """

    type: Literal["spid"] = "spid"
    gains: GainsConfig
    estimates: EstimatesConfig
    bounds: BoundsConfig
    saturation: SaturationConfig = Field(default_factory=SaturationConfig)
    adapt: bool = True
    limit_avoidance: LimitAvoidanceConfig | None = None
    torque_adaptation: Literal["paper", "complete"] = "paper"
    reference_path: ReferencePathConfig | None = None
    velocity_shaping: VelocityShapingConfig | None = None

    @model_serializer(mode="wrap")
    def _without_absent_path(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        """The section as written; ``reference_path`` only when given (paper YAML unchanged)."""
        data: dict[str, Any] = handler(self)
        for name in ("reference_path", "velocity_shaping"):
            if data.get(name, True) is None:
                data.pop(name)
        return data


@dataclass(frozen=True, eq=False)
class SPIDSettings:
    """The resolved SP-ID settings, one array per joint or parameter.

    Attributes:
        gains: the gains, sized (n,) or (l,).
        estimates: the initial estimates, sized.
        bounds: the projection bounds.
        saturation: the saturated function.
        adapt: whether the estimates adapt.
        limit_avoidance: the joint-limit barrier (an extension), or ``None``.
        torque_adaptation: ``"paper"`` (13) or ``"complete"`` (13c).
        reference_path: the moving set-point (an extension), or ``None``.
        velocity_shaping: the metric-shaped velocity reference (an extension), or ``None``.
    """

    gains: SPIDGains
    estimates: SPIDEstimates
    bounds: SPIDBounds
    saturation: SaturationFunction
    adapt: bool = True
    limit_avoidance: LimitAvoidance | None = None
    torque_adaptation: str = "paper"
    reference_path: ReferencePath | None = None
    velocity_shaping: VelocityShaping | None = None


def build_spid(settings: SPIDSettings, inputs: ControllerInputs) -> SPIDController:
    """A fresh SP-ID controller; it sees the regressor and the target only."""
    return SPIDController(
        inputs.regressor,
        inputs.target,
        settings.gains,
        settings.estimates,
        settings.bounds,
        saturation=settings.saturation,
        adapt=settings.adapt,
        limit_avoidance=settings.limit_avoidance,
        torque_adaptation=settings.torque_adaptation,
        reference_path=settings.reference_path,
        velocity_shaping=settings.velocity_shaping,
    )


def resolve_spid(section: SPIDConfig, context: ResolutionContext) -> SPIDSettings:
    """The section checked against the arm (lengths, names, bounds) as :class:`SPIDSettings`.

    Raises:
        ConfigError: a wrong length, an unknown or missing parameter, a lower bound not
            below its upper one, an initial estimate outside its bounds, an unknown
            saturation function; the path is the section's (``gains.K_v``,
            ``bounds.theta_J_max['tip_joint.x']``, ...).
    """
    est, bounds_cfg = section.estimates, section.bounds
    estimates_fields = {
        symbol: context.joint_vector(f"estimates.{key}", getattr(est, key))
        for key, symbol in ESTIMATE_SYMBOLS.items()
        if key not in ("theta_J", "K_N_prime_hat")
    }
    estimates_fields["theta_KN_prime"] = (
        context.joint_vector("estimates.K_N_prime_hat", est.K_N_prime_hat)
        if est.K_N_prime_hat is not None
        else estimates_fields["theta_K"].copy()
    )
    estimates = SPIDEstimates(
        theta_J=context.parameters("estimates.theta_J", est.theta_J), **estimates_fields
    )
    lower = context.parameters("bounds.theta_J_min", bounds_cfg.theta_J_min)
    upper = context.parameters("bounds.theta_J_max", bounds_cfg.theta_J_max)
    sized = resolve_gains(section.gains, context)
    saturation = resolve_saturation(section.saturation, context)
    barrier = resolve_limit_avoidance(section.limit_avoidance, context)
    path = resolve_reference_path(section.reference_path, context, estimates.theta_J)
    shaping = resolve_velocity_shaping(section.velocity_shaping, context)
    try:
        settings = SPIDSettings(
            gains=SPIDGains(**sized),
            estimates=estimates,
            bounds=SPIDBounds(lower, upper, bounds_cfg.theta_K_min),
            saturation=saturation,
            adapt=section.adapt,
            limit_avoidance=barrier,
            torque_adaptation=section.torque_adaptation,
            reference_path=path,
            velocity_shaping=shaping,
        )
        build_spid(settings, context.inputs())  # the controller's own checks
    except OutsideBoundsError as error:
        raise bounds_error(error, section, context) from None
    except InvalidParameterError as error:  # a rule of the law this module does not map
        raise context.fail("", str(error)) from None
    return settings


def spid_parts(resolved: ResolvedScenario) -> tuple[SPIDConfig, SPIDSettings]:
    """The SP-ID section and settings of a resolved scenario (the baselines' rules read them).

    Raises:
        ConfigError: the scenario's controller is not SP-ID.
    """
    section = resolved.scenario.controller
    settings = resolved.controller_settings
    if not isinstance(section, SPIDConfig) or not isinstance(settings, SPIDSettings):
        raise ConfigError(
            "controller.type",
            f"the baselines' gains are derived from an SP-ID scenario (type: spid); this one "
            f"names {section.type!r}",
        )
    return section, settings


#: The SP-ID controller, ``type: spid`` (registered by :mod:`rled_control.controllers`).
SPID: ControllerType[SPIDConfig, SPIDSettings] = ControllerType(
    name="spid",
    summary="SP-ID regulation, Liu & Poignet eqs. 9-15 and 36-40 (the paper's law)",
    section=SPIDConfig,
    resolve=resolve_spid,
    build=build_spid,
    from_spid=lambda resolved: spid_parts(resolved)[0],
    compared=True,
    stability_result="theorem",
    spid_estimates=True,
)
