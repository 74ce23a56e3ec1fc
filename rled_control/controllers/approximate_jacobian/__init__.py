"""The approximate-Jacobian baseline (fixed estimates, the cascade's law without adaptation)."""

from rled_control.controllers.approximate_jacobian.law import (
    ApproximateJacobianController,
)

__all__ = [
    "ApproximateJacobianController",
]
