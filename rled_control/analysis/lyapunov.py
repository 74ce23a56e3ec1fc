r"""SP-ID's Lyapunov functions and their claimed dissipation, evaluated at closed-loop states.

The paper's argument (Section III) is two identities: :math:`\dot V_1 = -W_1` (22)-(23) for
step 1 with :math:`\tilde I = 0`, and :math:`\dot V_2 = -W_2`,
:math:`W_2 = W_1 + \tilde I^T(R + K_D)\tilde I` (45), for the whole loop. This module writes
:math:`V_1` (18), :math:`W_1` (23), :math:`V_2` (43) and :math:`W_2` as code, for the law
as the toolkit builds it (the barrier's :math:`p = \hat J^T s(e) + \nabla\mathcal B(q)` in
place of :math:`\hat J^T s(e)`, the composite term inside :math:`\dot{\hat\theta}_J`, the
projected rates, and the complete-argument torque law of ``torque_adaptation="complete"``),
together with the terms the identities leave out (docs/DESIGN.md section 11):

* ``gain_weight`` (issue 22, item 1): :math:`V_1` weights z, v and Δθ_K by the *adapting*
  :math:`\hat K_N^{-1}`; its derivative
  :math:`-\tfrac12\sum_i (\dot{\hat\theta}_{K,i}/\hat\theta_{K,i}^2)
  (K_{N,i}K_{I,i}z_i^2 + K_{N,i}K_{v,i}v_i^2 + k_p\Delta\theta_{K,i}^2/L_{2,i})` is missing
  from (23). Zero for the complete law (constant weights);
* ``rate_approximation`` (item 3): (36) feeds forward :math:`\dot I_d` computed with
  :math:`\dot e \approx \hat J\dot q`; (42) then holds
  :math:`L(\dot I_{d,\mathrm{used}} - \dot I_d)` and :math:`\dot V_2` gains
  :math:`\tilde I^T L(\dot I_{d,\mathrm{used}} - \dot I_d)`, with
  :math:`\dot I_d - \dot I_{d,\mathrm{used}} = -\hat K_N^{-1} k_p \hat J^T(s'(e)\odot(J -
  \hat J)\dot q)`;
* ``current_coupling``: :math:`y^T K_N \tilde I`, the input disturbance of (17) in
  :math:`\dot V_1` (cancelled in :math:`\dot V_2` by the :math:`\hat K'_N` term, (44));
* ``stops``: :math:`y^T\tau_{\mathrm{stop}}`, the hard stops' torque (not in the paper's plant);
* ``voltage_limit``: :math:`\tilde I^T(u_{\mathrm{applied}} - u)`, a supply clip;
* ``actuator_cross``: the terms of :math:`\dot V_2` that (37)-(40) cancel (zero to round-off
  while the actuator estimates adapt; not zero with ``adapt=False``).

So, exactly, at every state,

.. math::

    \dot V_1 &= -W_1 + \text{gain\_weight} + \text{current\_coupling} + y^T\tau_{\mathrm{stop}}
        \\
    \dot V_2 &= -W_2 + \text{gain\_weight} + \text{rate\_approximation} + \text{stops}
        + \text{voltage\_limit} + \text{actuator\_cross}.

:func:`rled_control.analysis.along_run.along_run` checks both along a trajectory: :math:`\dot V` is
the derivative of V along the closed-loop right-hand side at each state (a fourth-order difference
of V along
:math:`f(x)`, so no integration error enters), and the central difference of V along the
recorded trajectory is reported beside it. The true system (M, C, g, B, J, K_N, L, R, K_E,
θ_J) enters V and W; the controller never sees it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from rled_control.analysis.lyapunov_path import (
    NO_PATH_TERMS,
    PathSetPoint,
    path_offsets,
    path_set_point,
    path_terms,
)
from rled_control.analysis.lyapunov_shaping import shaping_offset, shaping_terms
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.controllers.spid import SPIDController
    from rled_control.plant import RLEDPlant

__all__ = [
    "ARGUMENT_COMPLETE",
    "LyapunovModel",
    "centred_model",
    "LyapunovTerms",
    "closed_loop_rhs",
    "lyapunov_model",
    "lyapunov_terms",
    "terms_at",
]

#: Largest relative residual for which an argument counts as complete (issue 22).
ARGUMENT_COMPLETE = 1e-6
#: Time step [s] of the difference of V along the right-hand side (fourth-order stencil).
DIRECTION_STEP = 1e-5

Array = np.ndarray


class LyapunovTerms(NamedTuple):
    """V, W and the named extra terms at one closed-loop state (module docstring).

    Attributes:
        V1: V₁ of (18) (with the barrier and the law's weights). [J]
        V2: V₂ of (43). [J]
        W1: W₁ of (23) (generalised: p, the composite and projected rates). [W]
        W2: W₁ + Ĩᵀ(R + K_D)Ĩ (45). [W]
        gain_weight: the derivative of V₁'s K̂_N⁻¹ weights (item 1). [W]
        rate_approximation: Ĩᵀ L (İ_d,used − İ_d) (item 3). [W]
        current_coupling: yᵀ K_N Ĩ. [W]
        stops: yᵀ τ_stop. [W]
        voltage_limit: Ĩᵀ (u_applied − u). [W]
        actuator_cross: the terms (37)-(40) cancel. [W]
        path_reference, path_cross, path_feed_forward, path_null_space, path_current: the
            terms of a reference path (:mod:`rled_control.analysis.lyapunov_path`; 0 without
            one). [W]
        shaping, shaping_current: the velocity shaping's (lyapunov_shaping; 0 without). [W]
        pull_ratio: (24)'s left side over (k_p + 1)‖s‖², [k_p pᵀK_N K̂_N⁻¹p + pᵀg]/((k_p +
            1)‖s‖²) (K_N K̂_N⁻¹ → I for the complete law, g → g − g(q*) centred at the rest;
            ``nan`` at s = 0): a k_0 > 0 of (24) needs it ≥ k_0 everywhere.
    """

    V1: float
    V2: float
    W1: float
    W2: float
    gain_weight: float
    rate_approximation: float
    current_coupling: float
    stops: float
    voltage_limit: float
    actuator_cross: float
    pull_ratio: float
    path_reference: float = 0.0
    path_cross: float = 0.0
    path_feed_forward: float = 0.0
    path_null_space: float = 0.0
    path_current: float = 0.0
    shaping: float = 0.0
    shaping_current: float = 0.0


def _vector(value: ArrayLike, size: int) -> Array:
    return np.broadcast_to(np.asarray(value, dtype=float), (size,)).astype(float)


@dataclass(frozen=True)
class LyapunovModel:
    """What V and W read: the true plant, the controller's law and gains, the true θ_J."""

    plant: RLEDPlant
    controller: SPIDController
    theta_J: Array
    complete: bool
    gains: dict[str, Array]
    rest_q: Array | None = None
    rest_z: Array | None = None


def closed_loop_rhs(plant: RLEDPlant, controller: SPIDController) -> Callable[[Array], Array]:
    """X = (q, q̇, I, controller state) ↦ ẋ, the simulation's own right-hand side."""
    split = plant.state_size
    clip = None if plant.actuators.voltage_limit is None else plant.actuators.clip_voltage

    def rhs(x: Array) -> Array:
        out = controller.step(plant.measure(x[:split]), x[split:])
        voltage = out.voltage if clip is None else clip(out.voltage)
        return np.concatenate((plant.derivative(0.0, x[:split], voltage), out.state_derivative))

    return rhs


def _parts(model: LyapunovModel, x: Array) -> dict[str, object]:
    """The common quantities of V and W at the state x."""
    plant, controller = model.plant, model.controller
    n, split = plant.n, plant.state_size
    law = controller.desired_current_law
    regressor = controller.regressor
    q, qd, current = x[:n], x[n : 2 * n], x[2 * n : split]
    blocks = controller.unpack_state(x[split:])
    theta_J, theta_K = law.projected(blocks.theta_J, blocks.theta_K)
    measurement = plant.measure(x[:split])
    set_point = path_set_point(controller, x[split:])  # a moving X_r(τ), or None: X_d
    error = measurement.X - (controller.target if set_point is None else set_point.X_r)
    saturation = controller.saturation
    s, s_prime = saturation.s(error), saturation.s_prime(error)
    J_hat = regressor.jacobian(q, theta_J)
    p = J_hat.T @ s
    barrier, curvature = 0.0, np.zeros(n)
    if controller.limit_avoidance is not None:
        terms = controller.limit_avoidance.terms(q)
        p = p + terms.gradient
        curvature = terms.curvature
        barrier = float(controller.limit_avoidance.potential(q))
    return {
        "q": q,
        "qd": qd,
        "I": current,
        "v": blocks.v,
        "z": blocks.z,
        "theta_J": theta_J,
        "theta_K": theta_K,
        "blocks": blocks,
        "measurement": measurement,
        "s": s,
        "s_prime": s_prime,
        "error": error,
        "J_hat": J_hat,
        "p": p,
        "barrier": barrier,
        "curvature": curvature,
        "set_point": set_point,
    }


def _gains(controller: SPIDController) -> dict[str, Array]:
    n = controller.n
    gains = controller.gains  # L_1, L_2 as given also when the law does not adapt
    sized = {name: _vector(getattr(gains, name), n) for name in ("K_v", "K_I", "Lambda", "L_2")}
    sized["L_1"] = _vector(gains.L_1, controller.l)
    for name in ("K_D", "L_L", "L_R", "L_E", "L_N"):
        sized[name] = _vector(getattr(gains, name), n)
    sized["L_2_complete"] = _vector(controller.desired_current_law.complete_torque_gain, n)
    return sized


def lyapunov_values(model: LyapunovModel, x: Array) -> tuple[float, float]:
    """(V₁, V₂) at x."""
    plant, controller = model.plant, model.controller
    arm, actuators = plant.arm, plant.actuators
    part = _parts(model, x)
    gains = model.gains
    k_p, alpha = float(controller.gains.k_p), float(controller.gains.alpha)
    q, qd = _array(part["q"]), _array(part["qd"])
    p, v, z = _array(part["p"]), _array(part["v"]), _array(part["z"])
    theta_K, theta_J = _array(part["theta_K"]), _array(part["theta_J"])
    mass = arm.mass_matrix(q)
    K_N = actuators.torque_constant
    delta_J = model.theta_J - theta_J
    delta_K = K_N - theta_K
    V1 = (
        0.5 * qd @ mass @ qd
        + alpha * qd @ mass @ p
        + k_p * float(np.sum(controller.saturation.S(_array(part["error"]))))
        + k_p * float(part["barrier"])  # type: ignore[arg-type]
        + 0.5 * k_p * float(delta_J @ (delta_J / gains["L_1"]))
    )
    if model.rest_q is not None and model.rest_z is not None:  # centred at the rest (item 2)
        rest_q = model.rest_q
        V1 += (
            arm.potential_energy(q)
            - arm.potential_energy(rest_q)
            - float(arm.gravity_torque(rest_q) @ (q - rest_q))
        )
        z = z - model.rest_z
    else:
        V1 += arm.potential_energy(q)
    if model.complete:  # constant weights (the complete law, DESIGN section 11)
        V1 += 0.5 * float(np.sum(gains["K_I"] * z * z + gains["K_v"] * v * v))
        V1 += 0.5 * float(np.sum(delta_K * delta_K / gains["L_2_complete"]))
    else:  # (18): weights K_N K̂_N⁻¹
        ratio = K_N / theta_K
        V1 += 0.5 * float(np.sum(ratio * (gains["K_I"] * z * z + gains["K_v"] * v * v)))
        V1 += 0.5 * k_p * float(np.sum(delta_K * delta_K / (theta_K * gains["L_2"])))
    blocks = part["blocks"]
    measurement = part["measurement"]
    out = controller.step(measurement, x[plant.state_size :])  # type: ignore[arg-type]
    I_tilde = _array(part["I"]) - out.desired_current
    V2 = V1 + 0.5 * float(np.sum(actuators.inductance * I_tilde * I_tilde))
    for truth, estimate, gain in (
        (actuators.inductance, blocks.theta_L, gains["L_L"]),  # type: ignore[attr-defined]
        (actuators.resistance, blocks.theta_R, gains["L_R"]),  # type: ignore[attr-defined]
        (actuators.back_emf, blocks.theta_KE, gains["L_E"]),  # type: ignore[attr-defined]
        (K_N, blocks.theta_KN_prime, gains["L_N"]),  # type: ignore[attr-defined]
    ):
        difference = truth - estimate
        V2 += 0.5 * float(np.sum(difference * difference / gain))
    return float(V1), float(V2)


def _array(value: object) -> Array:
    return np.asarray(value, dtype=float)


def lyapunov_terms(
    plant: RLEDPlant,
    controller: SPIDController,
    theta_J: ArrayLike,
    x: ArrayLike,
    *,
    rest_configuration: ArrayLike | None = None,
) -> LyapunovTerms:
    """V₁, V₂, W₁, W₂ and the named terms at one closed-loop state x (module docstring).

    Args:
        plant: the true plant.
        controller: the SP-ID controller (its law, gains and torque adaptation).
        theta_J: the true kinematic parameters θ_J (l,). [m]
        x: the closed-loop state (q, q̇, I, controller state).
        rest_configuration: q* to centre V at the rest (item 2; the complete law only), or
            ``None`` (the paper's origin).

    Raises:
        InvalidParameterError: a state or θ_J of the wrong size, or a centred evaluation of
            the paper's law.
    """
    model = lyapunov_model(plant, controller, theta_J)
    state = np.asarray(x, dtype=float)
    if rest_configuration is not None:
        model = centred_model(model, state[None, :], rest_configuration)
    if state.shape != (plant.state_size + controller.state_size,):
        raise InvalidParameterError(
            "x", state.shape, f"must be ({plant.state_size + controller.state_size},)"
        )
    return terms_at(model, state)


def lyapunov_model(
    plant: RLEDPlant, controller: SPIDController, theta_J: ArrayLike
) -> LyapunovModel:
    """The true system, the controller and its gains, as V and W need them (θ_J: the truth)."""
    from rled_control.controllers.spid import SPIDController

    if not isinstance(controller, SPIDController):
        raise InvalidParameterError(
            "controller",
            getattr(controller, "name", type(controller).__name__),
            "must be an SP-ID controller: V₁, V₂ of (18), (43) are SP-ID's",
        )
    theta = np.asarray(theta_J, dtype=float)
    if theta.shape != (controller.l,):
        raise InvalidParameterError("theta_J", theta.tolist(), f"must be ({controller.l},)")
    complete = controller.desired_current_law.torque_adaptation == "complete"
    return LyapunovModel(plant, controller, theta, complete, _gains(controller))


def terms_at(model: LyapunovModel, x: Array) -> LyapunovTerms:
    """V, W and every named term of the module docstring at the closed-loop state ``x``."""
    plant, controller = model.plant, model.controller
    arm, actuators = plant.arm, plant.actuators
    n, split = plant.n, plant.state_size
    part = _parts(model, x)
    gains = model.gains
    k_p, alpha = float(controller.gains.k_p), float(controller.gains.alpha)
    q, qd, current = _array(part["q"]), _array(part["qd"]), _array(part["I"])
    v, z, s, s_prime = (_array(part[k]) for k in ("v", "z", "s", "s_prime"))
    theta_J, theta_K = _array(part["theta_J"]), _array(part["theta_K"])
    J_hat, p, curvature = _array(part["J_hat"]), _array(part["p"]), _array(part["curvature"])
    blocks = part["blocks"]
    out = controller.step(part["measurement"], x[split:])  # type: ignore[arg-type]
    derivative = out.state_derivative
    sl = controller.desired_current_law.slices
    theta_J_dot, theta_K_dot = derivative[sl.theta_J], derivative[sl.theta_K]
    y, I_d, I_d_dot_used = out.y, out.desired_current, out.desired_current_rate
    set_point, offsets = part["set_point"], None
    y0 = y  # V₁'s q̇ + αp, the law's y without a path
    if isinstance(set_point, PathSetPoint):  # y = y₀ + δ_ff + δ_N (lyapunov_path)
        offsets = path_offsets(set_point, J_hat, q, alpha)
        y0 = y - offsets[0] - offsets[1]
    shaping_delta = shaping_offset(controller, q, s, J_hat)  # δ_S (lyapunov_shaping)
    y0 = y0 if shaping_delta is None else y0 - shaping_delta

    mass = arm.mass_matrix(q)
    coriolis = arm.coriolis_matrix(q, qd)
    mass_dot = coriolis + coriolis.T  # Ṁ = C + Cᵀ (Property 3)
    gravity = arm.gravity_torque(q)
    if model.rest_q is not None:  # centred at the rest: g(q) − g(q*) (item 2)
        gravity = gravity - arm.gravity_torque(model.rest_q)
    damping = plant.damping
    J = arm.jacobian(q)
    K_N = actuators.torque_constant
    delta_J = model.theta_J - theta_J
    delta_K = K_N - theta_K
    J_hat_dot = controller.regressor.jacobian_dot(q, qd, theta_J, theta_J_dot)
    s_dot = s_prime * (J @ qd)  # true ṡ
    p_dot = J_hat_dot.T @ s + J_hat.T @ s_dot + curvature * qd
    common = (
        qd @ damping @ qd
        - k_p * qd @ ((J - J_hat).T @ s)
        + alpha * (p @ (damping - mass_dot + coriolis) @ qd - p_dot @ mass @ qd)
        + k_p * float(delta_J @ (theta_J_dot / gains["L_1"]))
    )
    w = k_p * p + gains["K_v"] * v + gains["K_I"] * z
    if model.complete:
        W1 = (
            common
            + float(np.sum(gains["K_v"] * gains["Lambda"] * v * v))
            + alpha * p @ (k_p * p + gravity)
            + float(np.sum(delta_K * y * w / theta_K))
            + float(np.sum(delta_K * theta_K_dot / gains["L_2_complete"]))
        )
        gain_weight = 0.0
    else:
        ratio = K_N / theta_K
        W1 = (
            common
            + float(np.sum(ratio * gains["K_v"] * gains["Lambda"] * v * v))
            - k_p * qd @ ((1.0 - ratio) * p)
            + alpha * p @ (k_p * ratio * p + gravity)
            + k_p * float(np.sum(delta_K * theta_K_dot / (theta_K * gains["L_2"])))
        )
        gain_weight = -0.5 * float(
            np.sum(
                theta_K_dot
                / theta_K**2
                * (
                    K_N * gains["K_I"] * z * z
                    + K_N * gains["K_v"] * v * v
                    + k_p * delta_K * delta_K / gains["L_2"]
                )
            )
        )
    weight = np.ones(n) if model.complete else K_N / theta_K
    norm_s2 = float(s @ s)
    pull_ratio = (
        float(k_p * p @ (weight * p) + p @ gravity) / ((k_p + 1.0) * norm_s2)
        if norm_s2 > 0.0
        else math.nan
    )
    I_tilde = current - I_d
    resistance, inductance = actuators.resistance, actuators.inductance
    W2 = W1 + float(np.sum((resistance + gains["K_D"]) * I_tilde * I_tilde))
    # İ_d − İ_d,used = −K̂_N⁻¹ k_p Ĵᵀ (s' ⊙ (J − Ĵ) q̇)
    rate_error = -k_p * (J_hat.T @ (s_prime * ((J - J_hat) @ qd))) / theta_K
    rate_approximation = float(np.sum(I_tilde * inductance * (-rate_error)))
    coupling = float(y0 @ (K_N * I_tilde))
    stop_torque = None if plant.stops is None else plant.stops.torque(q, qd)
    stops = 0.0 if stop_torque is None else float(y0 @ stop_torque)
    voltage = out.voltage
    applied = voltage if actuators.voltage_limit is None else actuators.clip_voltage(voltage)
    voltage_limit = float(I_tilde @ (applied - voltage))
    rates = derivative[-4 * n :].reshape(4, n)  # the last four blocks
    # state order after the head: θ̂_L, θ̂_R, θ̂_KE, θ̂_K'N
    estimates = (
        blocks.theta_L,  # type: ignore[attr-defined]
        blocks.theta_R,  # type: ignore[attr-defined]
        blocks.theta_KE,  # type: ignore[attr-defined]
        blocks.theta_KN_prime,  # type: ignore[attr-defined]
    )
    truths = (inductance, resistance, actuators.back_emf, K_N)
    adaptation_gains = (gains["L_L"], gains["L_R"], gains["L_E"], gains["L_N"])
    signals = (I_d_dot_used, I_d, qd, -y)  # the regressors of (36) with u's signs
    cross = 0.0
    for estimate, truth, gain, signal, rate in zip(
        estimates, truths, adaptation_gains, signals, rates, strict=True
    ):
        error = estimate - truth
        cross += float(np.sum(I_tilde * signal * error)) + float(np.sum(error * rate / gain))
    extra = NO_PATH_TERMS
    if isinstance(set_point, PathSetPoint) and offsets is not None:
        extra = path_terms(model, part, set_point, offsets, mass=mass, I_tilde=I_tilde)
    shaped = (0.0, 0.0)
    if shaping_delta is not None:
        shaped = shaping_terms(model, part, shaping_delta, I_tilde=I_tilde)
    V1, V2 = lyapunov_values(model, x)
    return LyapunovTerms(
        V1=V1,
        V2=V2,
        W1=float(W1),
        W2=float(W2),
        gain_weight=gain_weight,
        rate_approximation=rate_approximation,
        current_coupling=coupling,
        stops=stops,
        voltage_limit=voltage_limit,
        actuator_cross=cross,
        pull_ratio=pull_ratio,
        **extra._asdict(),
        shaping=shaped[0],
        shaping_current=shaped[1],
    )


def centred_model(
    model: LyapunovModel, states: Array, rest_configuration: ArrayLike | None
) -> LyapunovModel:
    """The model with V centred at the rest (q*, z* = −K_I⁻¹ g(q*)) (item 2)."""
    import dataclasses

    from rled_control.arm.ik import inverse_kinematics

    if not model.complete:
        raise InvalidParameterError(
            "centred_at_rest",
            True,
            "is for torque_adaptation='complete': with the paper's (13) the weight K_N K̂_N⁻¹ "
            "of z moves z* with θ̂_K",
        )
    plant, controller = model.plant, model.controller
    n = plant.n
    if rest_configuration is None:
        seed = states[-1, :n] if states.ndim == 2 and states.shape[0] else None
        solution = inverse_kinematics(plant.arm, controller.target, seed=seed)
        if not solution.converged:
            raise InvalidParameterError(
                "target",
                controller.target.tolist(),
                f"is not reachable on the true model (closest {solution.residual:.3g} m)",
            )
        rest_q = np.asarray(solution.q, dtype=float)
    else:
        rest_q = np.asarray(rest_configuration, dtype=float)
    rest_z = -plant.arm.gravity_torque(rest_q) / model.gains["K_I"]
    return dataclasses.replace(model, rest_q=rest_q, rest_z=rest_z)
