"""The SP-ID controller's state and output: named blocks, their layout, and the estimates.

:class:`SPIDState` and :class:`SPIDOutput` (named arrays), :class:`StateSlices` and
:func:`spid_slices` (where each block lies in the state vector), :func:`unpack_state` and
:func:`unpack_state_many` (a state, a batch of states, split into views of its blocks), and
:func:`spid_estimate_info` (the estimates as the record describes them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from rled_control.controllers.base import EstimateInfo, TrueQuantity
from rled_control.controllers.desired_current.law import step_one_estimate_info
from rled_control.controllers.desired_current.values import StepOneSlices
from rled_control.controllers.spid.values import SPIDBounds
from rled_control.errors import InvalidParameterError

__all__ = [
    "SPIDOutput",
    "SPIDState",
    "StateSlices",
    "spid_estimate_info",
    "spid_slices",
    "unpack_state",
    "unpack_state_many",
]


class SPIDState(NamedTuple):
    """The controller state split into its blocks (views into the state vector).

    Attributes:
        v: filtered velocity of eq. (10) (n,).
        z: integral ∫y of eq. (9) (n,).
        theta_J: kinematic estimate θ̂_J (l,). [m]
        theta_K: diagonal of K̂_N (n,). [N·m/A]
        theta_L: diagonal of L̂ (n,). [H]
        theta_R: diagonal of R̂ (n,). [Ω]
        theta_KE: diagonal of K̂_E (n,). [V·s/rad]
        theta_KN_prime: diagonal of K̂'_N (n,). [N·m/A]
    """

    v: np.ndarray
    z: np.ndarray
    theta_J: np.ndarray
    theta_K: np.ndarray
    theta_L: np.ndarray
    theta_R: np.ndarray
    theta_KE: np.ndarray
    theta_KN_prime: np.ndarray


class SPIDOutput(NamedTuple):
    """One evaluation of the SP-ID law.

    Attributes:
        voltage: armature voltages u of eq. (36) (n,), before any voltage limit. [V]
        state_derivative: time derivative of the controller state (state_size,).
        desired_current: I_d of eq. (9) (n,). [A]
        desired_current_rate: İ_d (n,), analytic (module docstring). [A/s]
        error: e = X − X_d (m,). [m]
        y: the signal y of eq. (11) (n,).
    """

    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    desired_current_rate: np.ndarray
    error: np.ndarray
    y: np.ndarray


def spid_estimate_info(n: int, l: int, bounds: SPIDBounds) -> tuple[EstimateInfo, ...]:  # noqa: E741
    """The SP-ID controller's adaptive estimates, in the order its figures show them.

    θ̂_J and θ̂_K are kept within ``bounds`` by the projections (14)-(15), and θ̂_K > 0
    because :math:`I_d` divides by it; the actuator estimates of (37)-(40) are not projected.

    Args:
        n: number of joints.
        l: number of kinematic parameters.
        bounds: the projection bounds.
    """

    def per_joint(
        name: str, symbol: str, meaning: str, unit: str, truth: TrueQuantity, equation: str
    ) -> EstimateInfo:
        return EstimateInfo(name, symbol, meaning, unit, "joint", n, truth=truth, equation=equation)

    kinematic, torque = step_one_estimate_info(n, l, bounds)  # (12)-(15)
    return (
        kinematic,
        torque,
        per_joint(
            "theta_KN_prime",
            r"\hat K'_N",
            "diagonal of K̂'_N in u",
            "N·m/A",
            "torque_constant",
            "40",
        ),
        per_joint("theta_L", r"\hat L", "diagonal of L̂", "H", "inductance", "37"),
        per_joint("theta_R", r"\hat R", "diagonal of R̂", "Ω", "resistance", "38"),
        per_joint("theta_KE", r"\hat K_E", "diagonal of K̂_E", "V·s/rad", "back_emf", "39"),
    )


@dataclass(frozen=True)
class StateSlices:
    """Where each block of :class:`SPIDState` lies in the state vector.

    ``tau`` is the clock τ of a reference path (the last entry of step 1's head, before the
    actuator blocks), ``None`` without one.
    """

    v: slice
    z: slice
    theta_J: slice
    theta_K: slice
    theta_L: slice
    theta_R: slice
    theta_KE: slice
    theta_KN_prime: slice
    size: int
    tau: slice | None = None


def spid_slices(head: StepOneSlices, n: int) -> StateSlices:
    """The layout of the state: step 1's head ``[v, z, θ̂_J, θ̂_K]``, then the actuator blocks.

    The actuator blocks θ̂_L, θ̂_R, θ̂_KE, θ̂_K'N follow the head, n entries each, in the
    order of :class:`SPIDState`. With a reference path the head ends with the clock τ:
    ``[v, z, θ̂_J, θ̂_K, τ, θ̂_L, θ̂_R, θ̂_KE, θ̂_K'N]`` (7n + l + 1).

    Args:
        head: where step 1's blocks lie (the desired-current law's slices).
        n: number of joints.
    """
    edges = np.cumsum([head.size] + [n] * 4).tolist()
    actuator = {name: slice(edges[i], edges[i + 1]) for i, name in enumerate(SPIDState._fields[4:])}
    return StateSlices(
        v=head.v,
        z=head.z,
        theta_J=head.theta_J,
        theta_K=head.theta_K,
        size=edges[-1],
        tau=head.tau,
        **actuator,
    )


def unpack_state(slices: StateSlices, state: np.ndarray) -> SPIDState:
    """Split a controller state (state_size,) into views of its blocks at ``slices``.

    Raises:
        InvalidParameterError: wrong shape.
    """
    x = np.asarray(state, dtype=float)
    if x.shape != (slices.size,):
        raise InvalidParameterError(
            "state", state, f"controller state must have shape ({slices.size},)"
        )
    sl = slices
    return SPIDState(
        x[sl.v],
        x[sl.z],
        x[sl.theta_J],
        x[sl.theta_K],
        x[sl.theta_L],
        x[sl.theta_R],
        x[sl.theta_KE],
        x[sl.theta_KN_prime],
    )


def unpack_state_many(slices: StateSlices, states: np.ndarray) -> SPIDState:
    """Split a batch of states (N, state_size) into (N, ·) views of the blocks at ``slices``."""
    sl = slices
    x = np.asarray(states, dtype=float)
    return SPIDState(
        x[:, sl.v],
        x[:, sl.z],
        x[:, sl.theta_J],
        x[:, sl.theta_K],
        x[:, sl.theta_L],
        x[:, sl.theta_R],
        x[:, sl.theta_KE],
        x[:, sl.theta_KN_prime],
    )
