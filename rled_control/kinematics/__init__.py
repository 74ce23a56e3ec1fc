"""Kinematic regressor Y_J of any serial URDF chain (DESIGN.md section 2).

:class:`KinematicRegressor` derives the task map h(q, θ), the Jacobian Ĵ = ∂h/∂q, the
regressor Y_J with Ĵ(q, θ)q̇ = Y_J(q, q̇)θ + Y₀(q, q̇), and dĴ/dt, symbolically from the URDF,
and evaluates them with generated (cached) numeric code.
"""

from rled_control.kinematics.chain import (
    ChainJoint,
    ClosedChainError,
    MimicJointError,
    SerialChain,
    UnreachableTipError,
    chain_of_description,
    parse_chain,
)
from rled_control.kinematics.regressor import BuildInfo, KinematicRegressor

__all__ = [
    "BuildInfo",
    "ChainJoint",
    "ClosedChainError",
    "KinematicRegressor",
    "MimicJointError",
    "SerialChain",
    "UnreachableTipError",
    "chain_of_description",
    "parse_chain",
]
