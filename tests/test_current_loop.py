"""The baselines' PI current loop: its tuning rule and its closed loop on the motor's circuit.

The loop drives the motor circuit (5), L İ + R I + K_E q̇ = u, at a constant joint speed; the
current is integrated with SciPy and compared with the closed form the tuning rule promises
(exact estimates: a first-order lag of bandwidth ω_c) and with SciPy's own step response of
the closed-loop transfer function (wrong estimates).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from scipy.integrate import solve_ivp

from rled_control.controllers import PICurrentLoop, spid_equivalent_bandwidth
from rled_control.errors import InvalidParameterError

L = np.array([1.0, 0.4])  # [H]
R = np.array([15.0, 3.0])  # [Ω]
K_E = np.array([10.0, 8.0])  # [V·s/rad]
SPEED = np.array([0.7, -1.3])  # [rad/s] constant joint speed (back-EMF the loop must feed)
I_D = np.array([2.0, -0.5])  # [A] the step asked for


def circuit_response(loop: PICurrentLoop, times: np.ndarray) -> np.ndarray:
    """I(t) (len(times), 2) of the motor circuit under the PI loop, from I = 0, ξ = 0."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        current, integral = x[:2], x[2:]
        u = loop.voltage(I_D, current, SPEED, integral)
        return np.concatenate(((u - R * current - K_E * SPEED) / L, I_D - current))

    solution = solve_ivp(
        rhs, (0.0, times[-1]), np.zeros(4), t_eval=times, rtol=1e-10, atol=1e-12, method="LSODA"
    )
    return np.asarray(solution.y[:2].T)


def test_exact_estimates_give_a_first_order_lag_of_the_bandwidth() -> None:
    """K_Pc = ω_c L, K_Ic = ω_c R, K̂_E = K_E: I(t) = I_d (1 − e^{−ω_c t}) on each joint."""
    bandwidth = np.array([120.0, 40.0])
    loop = PICurrentLoop.tuned(bandwidth, L, R, K_E)
    times = np.linspace(0.0, 0.2, 401)
    expected = I_D * (1.0 - np.exp(-np.outer(times, bandwidth)))
    np.testing.assert_allclose(circuit_response(loop, times), expected, atol=1e-7)


def test_wrong_estimates_follow_the_closed_loop_transfer_function() -> None:
    """L̂ ≠ L, R̂ ≠ R: I/I_d = (K_Pc s + K_Ic)/(L s² + (R + K_Pc) s + K_Ic) (SciPy's step)."""
    L_hat, R_hat = 2.5 * L, np.array([10.0, 4.0])
    loop = PICurrentLoop.tuned(100.0, L_hat, R_hat, K_E)
    times = np.linspace(0.0, 1.0, 501)
    simulated = circuit_response(loop, times)
    for j in range(2):
        K_P, K_I = loop.proportional[j], loop.integral[j]
        system = signal.lti([K_P, K_I], [L[j], R[j] + K_P, K_I])
        _, response = signal.step(system, T=times)
        np.testing.assert_allclose(simulated[:, j], I_D[j] * response, atol=1e-6)


def test_spid_equivalent_bandwidth_gives_spid_proportional_gain() -> None:
    """ω_c = (R̂ + K_D)/L̂, so the tuned K_Pc = ω_c L̂ is R̂ + K_D (the paper's values)."""
    L_hat, R_hat, K_D = np.array([2.5, 2.5]), np.array([10.0, 12.0]), 300.0
    bandwidth = spid_equivalent_bandwidth(L_hat, R_hat, K_D)
    np.testing.assert_allclose(bandwidth, [124.0, 124.8])
    loop = PICurrentLoop.tuned(bandwidth, L_hat, R_hat, [15.0, 10.0])
    np.testing.assert_allclose(loop.proportional, R_hat + K_D)
    np.testing.assert_allclose(loop.integral, bandwidth * R_hat)
    assert loop.to_dict()["bandwidth"] == pytest.approx([124.0, 124.8])


def test_invalid_loops_name_the_value() -> None:
    """Sizes that differ and non-positive gains are errors naming the value."""
    with pytest.raises(InvalidParameterError, match="integral"):
        PICurrentLoop(proportional=[1.0, 2.0], integral=[1.0, 2.0, 3.0], back_emf=1.0)
    with pytest.raises(InvalidParameterError, match="resistance"):
        PICurrentLoop.tuned(10.0, [1.0, 1.0], [1.0, -1.0], [1.0, 1.0])
    with pytest.raises(InvalidParameterError, match="have 3 entries"):
        PICurrentLoop.tuned([10.0, 20.0, 30.0], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0])
