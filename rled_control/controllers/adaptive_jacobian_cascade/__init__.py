"""The adaptive-Jacobian cascade baseline (Cheah-Liu-Slotine with a current loop)."""

from rled_control.controllers.adaptive_jacobian_cascade.law import (
    AdaptiveJacobianCascade,
    CascadeState,
)

__all__ = [
    "AdaptiveJacobianCascade",
    "CascadeState",
]
