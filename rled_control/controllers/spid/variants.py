"""The SP-ID controller rebuilt with one thing changed: frozen, retargeted, other gains.

:meth:`SPIDController.frozen <rled_control.controllers.spid.law.SPIDController.frozen>`,
:meth:`~rled_control.controllers.spid.law.SPIDController.retargeted` and
:meth:`~rled_control.controllers.spid.law.SPIDController.with_gains` delegate here: each is a
controller of the same class built from the same regressor, estimates, bounds, saturation,
barrier, torque law and velocity shaping, with one of them changed.

A reference path (the moving set-point, an extension) is planned for one target, from the
start, on θ̂_J(0); what each variant does with it:

* :func:`with_gains` keeps it (the same run with other gains);
* :func:`retargeted` drops it: a path to the old X_d says nothing about the way to a new one
  (a set-point sequence, :func:`rled_control.simulation.setpoints.run_setpoints`, runs the
  paper's law to each target; every segment is retargeted, so their states agree);
* :func:`frozen` drops it: the frozen law is linearised at its rest at the target
  (:mod:`rled_control.analysis.linearization`), and from T* on the law with a path is the law
  without one to the bit, so the rest and its linearisation are the path-less law's (whose
  state has no clock τ).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from rled_control.controllers.parts.reference_path import ReferencePath
    from rled_control.controllers.spid.law import SPIDController
    from rled_control.controllers.spid.values import SPIDGains

__all__ = ["frozen", "rebuilt", "retargeted", "with_gains"]


def rebuilt(
    controller: SPIDController,
    target: ArrayLike,
    gains: SPIDGains,
    adapt: bool,
    reference_path: ReferencePath | None,
) -> SPIDController:
    """``controller``'s class built anew with these four, everything else kept.

    Raises:
        InvalidParameterError: the constructor's checks (a target or gains of the wrong
            shape).
    """
    return type(controller)(
        controller.regressor,
        target,
        gains,
        controller.initial_estimates,
        controller.bounds,
        saturation=controller.saturation,
        adapt=adapt,
        limit_avoidance=controller.limit_avoidance,
        torque_adaptation=controller.torque_adaptation,
        reference_path=reference_path,
        velocity_shaping=controller.desired_current_law.velocity_shaping,
    )


def frozen(controller: SPIDController) -> SPIDController:
    """The same law with every adaptation rate zero, without a reference path (module doc)."""
    return rebuilt(controller, controller.target, controller.gains, False, None)


def retargeted(controller: SPIDController, target: ArrayLike) -> SPIDController:
    """The same controller for another X_d, without a reference path (module docstring)."""
    return rebuilt(controller, target, controller.gains, controller.adapt, None)


def with_gains(controller: SPIDController, gains: SPIDGains) -> SPIDController:
    """The same controller (its reference path too) with other gains."""
    return rebuilt(
        controller, controller.target, gains, controller.adapt, controller.reference_path
    )
