r"""The approximate-Jacobian cascade in a scenario: its section, resolution, rule, registration.

``controller: {type: approximate_jacobian, ...}``
(:class:`~rled_control.controllers.approximate_jacobian.law.ApproximateJacobianController`: the
paper's step 1 with θ̂_J, θ̂_K frozen at their initial values, then a PI current loop):

.. code-block:: yaml

    controller:
      type: approximate_jacobian
      gains: {k_p: 200.0, K_v: 1000.0, K_I: 260.0, Lambda: 12.0, alpha: 5.0}
      current_loop: {bandwidth: [124.0, 124.8]}  # [1/s]
      estimates: {theta_J: {joint2.x: 0.5, ...}, K_N_hat: [15.0, 12.0],
                  L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0]}
      saturation: {name: tanh}

No ``bounds`` and no adaptation gains: nothing adapts.

**Rule from an SP-ID scenario** (:func:`from_spid`): SP-ID's step-1 gains without L_1, L_2,
its saturation and barrier, its initial estimates held fixed, and the PI loop at SP-ID's
current-loop bandwidth
(:func:`rled_control.controllers.current_loop_config.current_loop_from_spid`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from rled_control.config.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
)
from rled_control.controllers.adaptive_jacobian_cascade.config import (
    CascadeEstimatesConfig,
    CascadeSettings,
    StepOneGainsConfig,
    cascade_estimates_from_spid,
    resolve_step_one,
    step_one_gains_from_spid,
)
from rled_control.controllers.approximate_jacobian.law import ApproximateJacobianController
from rled_control.controllers.current_loop_config import (
    CurrentLoopConfig,
    current_loop_from_spid,
)
from rled_control.controllers.spid.config import LimitAvoidanceConfig, SaturationConfig, spid_parts
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = ["APPROXIMATE_JACOBIAN", "ApproximateJacobianConfig"]


class ApproximateJacobianConfig(ControllerConfig):
    """``controller: {type: approximate_jacobian, ...}``.

    Attributes:
        type: ``"approximate_jacobian"``.
        gains: the step-1 gains (no adaptation gains).
        current_loop: the PI loop's bandwidth.
        estimates: θ̂_J, θ̂_K (held fixed) and the loop's L̂, R̂, K̂_E.
        saturation: s(e) (tanh by default).
        limit_avoidance: the joint-limit barrier (an extension), or ``None``.
    """

    type: Literal["approximate_jacobian"] = "approximate_jacobian"
    gains: StepOneGainsConfig
    current_loop: CurrentLoopConfig
    estimates: CascadeEstimatesConfig
    saturation: SaturationConfig = Field(default_factory=SaturationConfig)
    limit_avoidance: LimitAvoidanceConfig | None = None


def build_approximate(
    settings: CascadeSettings, inputs: ControllerInputs
) -> ApproximateJacobianController:
    """A fresh approximate-Jacobian cascade; it sees the regressor and the target only."""
    return ApproximateJacobianController(
        inputs.regressor,
        inputs.target,
        settings.gains,
        settings.theta_J,
        settings.theta_K,
        settings.current_loop,
        saturation=settings.saturation,
        limit_avoidance=settings.limit_avoidance,
    )


def resolve_approximate(
    section: ApproximateJacobianConfig, context: ResolutionContext
) -> CascadeSettings:
    """The section checked against the arm as :class:`CascadeSettings` (no bounds).

    Raises:
        ConfigError: a wrong length, an unknown parameter, an unknown saturation (the path
            is the section's).
    """
    settings = CascadeSettings(bounds=None, **resolve_step_one(section, context))
    try:
        build_approximate(settings, context.inputs())  # the controller's own checks
    except InvalidParameterError as error:
        raise context.fail("", str(error)) from None
    return settings


def from_spid(resolved: ResolvedScenario) -> ApproximateJacobianConfig:
    """SP-ID's step 1 without adaptation and a PI loop at SP-ID's current bandwidth."""
    spid, settings = spid_parts(resolved)
    return ApproximateJacobianConfig(
        gains=StepOneGainsConfig(**step_one_gains_from_spid(settings, adaptive=False)),
        current_loop=current_loop_from_spid(settings),
        estimates=cascade_estimates_from_spid(resolved),
        saturation=spid.saturation,
        limit_avoidance=spid.limit_avoidance,
    )


#: The approximate-Jacobian cascade, ``type: approximate_jacobian`` (registered by
#: :mod:`rled_control.controllers`).
APPROXIMATE_JACOBIAN: ControllerType[ApproximateJacobianConfig, CascadeSettings] = ControllerType(
    name="approximate_jacobian",
    summary=(
        "the paper's step 1, eqs. 9-11, with θ̂_J and θ̂_K frozen at their initial values, "
        "then a PI current loop"
    ),
    section=ApproximateJacobianConfig,
    resolve=resolve_approximate,
    build=build_approximate,
    from_spid=from_spid,
    compared=True,
)
