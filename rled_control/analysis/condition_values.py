"""The values :func:`~rled_control.analysis.conditions.sufficient_conditions` reports.

The sets sampled (:class:`ConditionSample`), the sampled constants
(:class:`ConditionConstants`), each condition with its margin (:class:`Condition`), every
sample's point and value (:class:`SampleValues`) and the whole (:class:`SufficientConditions`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

__all__ = [
    "Condition",
    "ConditionConstants",
    "ConditionSample",
    "SampleValues",
    "SufficientConditions",
]


@dataclass(frozen=True)
class ConditionSample:
    """The sets the constants were estimated over (the report prints them).

    Attributes:
        count: number of sampled configurations (and of (24)-(25) samples).
        seed: the seed of the draws.
        joint_ranges: the configuration box, ``(lower, upper)`` per joint. [rad or m]
        theta_J_ranges: θ̂_J's box ``(lower, upper)`` per parameter, or its one value when
            the law does not adapt it (lower = upper). [m]
        vertices: number of θ̂_J vertices evaluated for (20) at each configuration.
        all_vertices: whether those are all 2^l vertices.
        theta_K: the θ̂_K used (its initial value). [N·m/A]
        speed_bound: ω_j, the joint-speed bound. [rad/s or m/s]
        speed_source: where it comes from (``"URDF velocity limits"`` or ``"given"``).
    """

    count: int
    seed: int
    joint_ranges: tuple[tuple[float, float], ...]
    theta_J_ranges: tuple[tuple[float, float], ...]
    vertices: int
    all_vertices: bool
    theta_K: tuple[float, ...]
    speed_bound: tuple[float, ...]
    speed_source: str


@dataclass(frozen=True)
class ConditionConstants:
    """The sampled estimates of the paper's constants (:mod:`rled_control.analysis.conditions`).

    Attributes:
        c_hat: ĉ of (16), inf S(e)/s(e)².
        lambda_m: λ_m of (20).
        k_0: k_0 of (24) (``-inf`` under gravity).
        k_0_reason: why k_0 is what it is, in one sentence.
        c_0_quadratic: c_0', the part of c_0 from −ṡᵀĴMq̇.
        beta: β, the bound of the terms with a factor s.
        c_0: c_0 = c_0' + β/2 of (25).
        c_1: c_1 = β/2 of (25).
        damping_min: λ_min[B] of the true damping. [N·m·s/rad]
        c_Gamma: c_Γ of (33c), sup_q ‖Γ^½ Y_h L₁ B_s‖₂, the bound of the composite part of
            dĴ/dt (0 when Γ = 0).
    """

    c_hat: float
    lambda_m: float
    k_0: float
    k_0_reason: str
    c_0_quadratic: float
    beta: float
    c_0: float
    c_1: float
    damping_min: float
    c_Gamma: float = 0.0


@dataclass(frozen=True)
class Condition:
    """One of the paper's conditions with its margin (the left side, which must be > 0).

    Attributes:
        equation: its number, e.g. ``"20"``.
        statement: the inequality, e.g. ``"½ k_p ĉ − α² λ_m > 0"``.
        margin: the left side's value (negative: failed).
        holds: margin > 0.
    """

    equation: str
    statement: str
    margin: float

    @property
    def holds(self) -> bool:
        """Whether the margin is positive."""
        return bool(self.margin > 0.0)


class SampleValues(NamedTuple):
    """Every sample's point and value, for the local refinement of the suprema.

    Attributes:
        configurations: the sampled q (N, n).
        lambda_values: max over the vertices of λ_max[Ĵ M Ĵᵀ] at each q (N,).
        lambda_vertices: the vertex θ̂_J that gave it (N, l).
        thetas: the θ̂_J drawn for (24)-(25) (N, l).
        speeds: the q̇ drawn for (25) (N, n).
        c_0_ratios: −T_0/‖q̇‖² (N,).
        beta_ratios: −T_1/(‖s‖‖q̇‖) (N,) (``nan`` where s = 0).
        composite_gains: ‖N(q)‖₂ of (33c) at each q (N,), ``None`` when Γ = 0.
    """

    configurations: np.ndarray
    lambda_values: np.ndarray
    lambda_vertices: np.ndarray
    thetas: np.ndarray
    speeds: np.ndarray
    c_0_ratios: np.ndarray
    beta_ratios: np.ndarray
    composite_gains: np.ndarray | None = None


@dataclass(frozen=True)
class SufficientConditions:
    """The conditions (20), (33), (34) for a step-1 law's gains, and what they were built from.

    Attributes:
        conditions: (20), (33), (34), and (33c) when Γ > 0.
        constants: the sampled constants.
        sample: the sets sampled.
        gains: k_p and α used.
        values: every sample's point and value (``None`` if not kept).
    """

    conditions: tuple[Condition, ...]
    constants: ConditionConstants
    sample: ConditionSample
    gains: dict[str, float]
    values: SampleValues | None = None

    @property
    def hold(self) -> bool:
        """Whether every condition holds on the sample."""
        return all(condition.holds for condition in self.conditions)
