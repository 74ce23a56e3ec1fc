r"""The PI current loop of the baselines in a scenario: its section and its actuator estimates.

Every baseline (``adaptive_jacobian_cascade``, ``approximate_jacobian``, ``ta_pd``) turns its
desired current into a voltage with the PI loop of
:mod:`rled_control.controllers.parts.current_loop`, tuned from the initial actuator estimates:

.. code-block:: yaml

    current_loop: {bandwidth: 125.0}  # ω_c [1/s]: K_Pc = ω_c L̂, K_Ic = ω_c R̂
    estimates: {L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0], ...}

The estimates keep the YAML keys of SP-ID's (``L_hat``, ``R_hat``, ``K_E_hat``, the symbols
``theta_L``, ``theta_R``, ``theta_KE`` in the code). :func:`current_loop_from_spid` is the
rule the comparison uses: ω_c = (R̂ + K_D)/L̂, SP-ID's own current-loop bandwidth on the same
estimates (:func:`~rled_control.controllers.parts.current_loop.spid_equivalent_bandwidth`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rled_control.config.values import ConfigSection, PositiveVector
from rled_control.controllers.parts.current_loop import PICurrentLoop, spid_equivalent_bandwidth
from rled_control.controllers.spid.config import SPIDSettings
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    import numpy as np

    from rled_control.scenario.resolution import ResolutionContext

__all__ = [
    "ActuatorEstimatesConfig",
    "CurrentLoopConfig",
    "current_loop_from_spid",
    "joint_values",
    "resolve_current_loop",
]


class CurrentLoopConfig(ConfigSection):
    r"""The PI current loop: :math:`K_{Pc} = \omega_c \hat L`, :math:`K_{Ic} = \omega_c \hat R`.

    Attributes:
        bandwidth: :math:`\omega_c`, a number for every joint or one per joint; the loop's
            closed-loop bandwidth when L̂, R̂ are exact.  # [1/s]
    """

    bandwidth: PositiveVector  # [1/s]


class ActuatorEstimatesConfig(ConfigSection):
    r"""The initial actuator estimates the PI loop is tuned from (not adapted).

    Attributes:
        L_hat: :math:`\hat L`, code ``theta_L``.  # [H]
        R_hat: :math:`\hat R`, code ``theta_R``.  # [Ω]
        K_E_hat: :math:`\hat K_E` fed forward, code ``theta_KE``.  # [V·s/rad]
    """

    L_hat: PositiveVector  # [H]
    R_hat: PositiveVector  # [Ω]
    K_E_hat: PositiveVector  # [V·s/rad]


def resolve_current_loop(
    loop: CurrentLoopConfig, estimates: ActuatorEstimatesConfig, context: ResolutionContext
) -> PICurrentLoop:
    """The tuned :class:`PICurrentLoop` (lengths checked, paths ``current_loop.bandwidth``, ...)."""
    try:
        return PICurrentLoop.tuned(
            context.joint_vector("current_loop.bandwidth", loop.bandwidth),
            context.joint_vector("estimates.L_hat", estimates.L_hat),
            context.joint_vector("estimates.R_hat", estimates.R_hat),
            context.joint_vector("estimates.K_E_hat", estimates.K_E_hat),
        )
    except InvalidParameterError as error:
        raise context.fail("current_loop", str(error)) from None


def joint_values(values: np.ndarray) -> float | tuple[float, ...]:
    """Per-joint values as a config writes them: one number when they are all equal."""
    listed = tuple(float(v) for v in values.reshape(-1))
    return listed[0] if len(set(listed)) == 1 else listed


def current_loop_from_spid(settings: SPIDSettings) -> CurrentLoopConfig:
    """The comparison's rule: ω_c = (R̂ + K_D)/L̂ from SP-ID's K_D and initial L̂, R̂."""
    estimates = settings.estimates
    bandwidth = spid_equivalent_bandwidth(estimates.theta_L, estimates.theta_R, settings.gains.K_D)
    return CurrentLoopConfig(bandwidth=joint_values(bandwidth))


def actuator_estimates_from_spid(settings: SPIDSettings) -> ActuatorEstimatesConfig:
    """SP-ID's initial L̂, R̂, K̂_E as the baselines' actuator estimates."""
    estimates = settings.estimates
    return ActuatorEstimatesConfig(
        L_hat=joint_values(estimates.theta_L),
        R_hat=joint_values(estimates.theta_R),
        K_E_hat=joint_values(estimates.theta_KE),
    )
