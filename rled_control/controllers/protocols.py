"""What the controllers need of the objects they are built from (structural types).

:class:`KinematicRegressorLike` is what a law needs of the kinematic regressor (the chain's
structure, never the true parameters); :class:`ProjectionBounds` what step 1 needs of the
bounds of (14)-(15) (:class:`~rled_control.controllers.spid.law.SPIDBounds`);
:class:`StepOneGainsLike` the step-1 gains both
:class:`~rled_control.controllers.spid.law.SPIDGains` and
:class:`~rled_control.controllers.desired_current.law.DesiredCurrentGains` have.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["KinematicRegressorLike", "ProjectionBounds", "StepOneGainsLike"]


class KinematicRegressorLike(Protocol):
    """What the controller needs of :class:`rled_control.kinematics.KinematicRegressor`."""

    @property
    def names(self) -> tuple[str, ...]:
        """Kinematic parameter names (l,)."""

    @property
    def n(self) -> int:
        """Number of joints."""

    @property
    def m(self) -> int:
        """Task-space dimension."""

    @property
    def l(self) -> int:  # noqa: E743 (the paper's symbol)
        """Number of kinematic parameters."""

    def position(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """h(q, θ) (m,), the believed tip (composite term only)."""

    def jacobian(self, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Ĵ(q, θ) (m, n)."""

    def Y(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:  # noqa: N802
        """Y_J(q, q̇) (m, l)."""

    def Y_h(self, q: np.ndarray) -> np.ndarray:  # noqa: N802
        """The position regressor ∂h/∂θ at q (m, l) (composite term only)."""

    def jacobian_dot(
        self, q: np.ndarray, qd: np.ndarray, theta: np.ndarray, theta_dot: np.ndarray
    ) -> np.ndarray:
        """d/dt Ĵ along (q̇, θ̇) (m, n)."""


class ProjectionBounds(Protocol):
    """The projection bounds of (14)-(15) (:class:`~.controllers.spid.law.SPIDBounds`)."""

    @property
    def theta_J_min(self) -> np.ndarray:
        """Lower bounds of θ̂_J (l,) [m]."""

    @property
    def theta_J_max(self) -> np.ndarray:
        """Upper bounds of θ̂_J (l,) [m]."""

    @property
    def theta_K_min(self) -> float:
        """Lower bound of every θ̂_K entry (> 0) [N·m/A]."""


class StepOneGainsLike(Protocol):
    """The step-1 gains of :class:`DesiredCurrentGains` or :class:`SPIDGains`."""

    @property
    def k_p(self) -> float:
        """k_p (eq. 9)."""

    @property
    def K_v(self) -> np.ndarray:  # noqa: N802
        """K_v (eq. 9)."""

    @property
    def K_I(self) -> np.ndarray:  # noqa: N802
        """K_I (eq. 9)."""

    @property
    def Lambda(self) -> np.ndarray:  # noqa: N802
        """Λ (eq. 10)."""

    @property
    def alpha(self) -> float:
        """α (eqs. 10-11)."""

    @property
    def L_1(self) -> np.ndarray | None:  # noqa: N802
        """L_1 (eq. 12)."""

    @property
    def L_2(self) -> np.ndarray | None:  # noqa: N802
        """L_2 (eq. 13)."""

    @property
    def Gamma(self) -> np.ndarray:  # noqa: N802
        """Γ ⪰ 0 of the composite kinematic term (an extension of (12); 0: the paper's law)."""
