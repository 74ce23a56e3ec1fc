r"""A baseline: the paper's step 1 with its estimates frozen, then a PI current loop.

The desired current (9)-(11) of Liu & Poignet with the kinematic estimate and the torque
constant held at their initial values, :math:`\hat\theta_J(0)` and :math:`\hat\theta_K(0)`
(an *approximate* Jacobian :math:`\hat J(q) = J(q, \hat\theta_J(0))`, no adaptation), with
:math:`e = X - X_d`:

.. math::

    I_d &= -\hat K_N(0)^{-1}\left(\hat J^T(q) K_p s(e) + K_v v + K_I z\right), \quad
        \dot z = y \qquad (9) \\
    \dot v &= -\Lambda v + \dot q + \alpha \hat J^T(q) s(e) \qquad (10) \\
    y &= \dot q + \alpha \hat J^T(q) s(e) \qquad (11)

then the PI current loop of :mod:`rled_control.controllers.parts.current_loop`,
:math:`u = K_{Pc}(I_d - I) + K_{Ic}\xi + \hat K_E \dot q`, :math:`\dot\xi = I_d - I`.

It is the adaptive cascade (:mod:`rled_control.controllers.adaptive_jacobian_cascade.law`)
without (12)-(15): what adapting θ̂_J and θ̂_K buys is the difference between the two. With
a wrong Ĵ the transposed-Jacobian law rests where :math:`\hat J^T s(e)` and the integral
balance, which is still X = X_d when Ĵ has full rank (the integral removes the rest), so the
difference shows in the transient. θ̂_J and θ̂_K stay in the state (with zero rate) so that
the record shows the values the law used.

State (4n + l): ``[v, z, θ̂_J, θ̂_K, ξ]``. No projection bounds: nothing moves.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rled_control.controllers.adaptive_jacobian_cascade.law import AdaptiveJacobianCascade
from rled_control.controllers.desired_current.law import DesiredCurrentGains
from rled_control.controllers.parts.current_loop import PICurrentLoop
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.parameters import vector
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.protocols import KinematicRegressorLike
from rled_control.controllers.spid.law import SPIDBounds
from rled_control.errors import InvalidParameterError

__all__ = ["ApproximateJacobianController"]

#: Floor of θ̂_K the unbounded law keeps, at most this fraction of the smallest θ̂_K(0) [-]
#: (it never acts: θ̂_K does not move).
_FLOOR_FRACTION = 0.5


class ApproximateJacobianController(AdaptiveJacobianCascade):
    """The step-1 law with θ̂_J and θ̂_K frozen, tracked by a PI current loop (module docstring).

    Args:
        regressor: the kinematic regressor (structure only).
        target: X_d (m,). [m]
        gains: the step-1 gains (``L_1``, ``L_2`` unused).
        theta_J: the kinematic estimate used throughout (l,). [m]
        theta_K: the torque-constant estimate used throughout, a scalar or (n,). [N·m/A]
        current_loop: the PI loop.
        saturation: s(e) (default tanh).
        limit_avoidance: the joint-limit barrier, or ``None``.

    Raises:
        InvalidParameterError: wrong sizes (named), a non-positive θ̂_K.
    """

    name = "approximate_jacobian"

    def __init__(
        self,
        regressor: KinematicRegressorLike,
        target: ArrayLike,
        gains: DesiredCurrentGains,
        theta_J: ArrayLike,
        theta_K: ArrayLike,
        current_loop: PICurrentLoop,
        saturation: SaturationFunction | None = None,
        limit_avoidance: LimitAvoidance | None = None,
    ) -> None:
        theta_K_array = vector("theta_K", theta_K)
        if theta_K_array.size == 0 or not np.all(theta_K_array > 0.0):
            raise InvalidParameterError(
                "theta_K", theta_K, "every entry must be positive (> 0): I_d divides by it"
            )
        floor = min(1e-3, _FLOOR_FRACTION * float(np.min(theta_K_array)))
        l = int(regressor.l)  # noqa: E741
        unbounded = SPIDBounds(np.full(l, -np.inf), np.full(l, np.inf), floor)
        super().__init__(
            regressor,
            target,
            gains,
            theta_J,
            theta_K_array,
            unbounded,
            current_loop,
            saturation=saturation,
            limit_avoidance=limit_avoidance,
            adapt=False,
        )

    def frozen(self) -> ApproximateJacobianController:
        """Itself: its estimates never move."""
        return self
