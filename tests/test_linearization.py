"""The closed loop linearised at the target: against independent models, and its verdicts.

The generic linearisation (finite differences of the simulation's right-hand side at the rest
Gauss-Newton finds) is checked against: the design model
:func:`rled_control.design.defaults.mechanical_loop_modes` in the ideal-current limit (exact
estimates, K_D → large); a hand-written linear model of the oracle ``ta_pd`` with its PI
current loop; and the closed-form rest of SP-ID. The paper's α raised to 20 (which
``rled_control/defaults.py`` reports unstable) must be flagged, the paper's own α not.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from rled_control.analysis.linearization import (
    EquilibriumNotFoundError,
    closed_loop_equilibrium,
    dynamic_states,
    linearise_closed_loop,
)
from rled_control.arm.ik import inverse_kinematics
from rled_control.controllers import PICurrentLoop, SPIDController
from rled_control.controllers.parts.saturation import Tanh
from rled_control.controllers.ta_pd.law import TakegakiArimotoGains, TakegakiArimotoPD
from rled_control.design.defaults import mechanical_loop_modes
from rled_control.plant.actuators import Actuators
from rled_control.plant.rled_plant import RLEDPlant
from tests import spid_setup as paper
from tests.test_spid import rig


def gravity_stiffness(plant: RLEDPlant, q: np.ndarray, step: float = 1e-6) -> np.ndarray:
    """∂g/∂q (n, n) by central differences."""
    columns = [
        (plant.arm.gravity_torque(q + step * e) - plant.arm.gravity_torque(q - step * e))
        / (2 * step)
        for e in np.eye(plant.n)
    ]
    return np.array(columns).T


def goal() -> np.ndarray:
    """The paper's target configuration nearest its start (true inverse kinematics)."""
    return inverse_kinematics(paper.arm(), paper.TARGET, seed=paper.initial_joints()).q


def sorted_modes(values: np.ndarray) -> np.ndarray:
    """Eigenvalues sorted by (real part, |imaginary part|)."""
    values = np.asarray(values, dtype=complex)
    return values[np.lexsort((np.abs(values.imag), values.real))]


def test_ideal_current_limit_is_the_design_model() -> None:
    """Exact estimates, K_D = 10⁵ V/A, B → 0: SP-ID's 4n slow modes are mechanical_loop_modes'.

    The design model assumes I = I_d and K̂_N = K_N, Ĵ = J, s'(0) = 1, no damping B; the
    current loop then sits at −(R + K_D)/L, far from the mechanical modes it leaves behind.
    """
    plant = RLEDPlant(paper.arm(), paper.ACTUATORS, np.full(2, 1e-9))
    controller = paper.controller(None, adapt=False, K_D=1e5)
    loop = linearise_closed_loop(plant, controller, paper.initial_joints())
    q = loop.state[:2]
    gains = controller.gains
    design = mechanical_loop_modes(
        plant.arm.mass_matrix(q),
        plant.arm.jacobian(q),
        gravity_stiffness(plant, q),
        alpha=gains.alpha,
        k_p=gains.k_p,
        K_v=np.full(2, float(gains.K_v)),
        K_I=np.full(2, float(gains.K_I)),
        Lambda=np.full(2, float(gains.Lambda)),
    )
    slow = np.array([mode.eigenvalue for mode in loop.modes if abs(mode.eigenvalue) < 1e3])
    assert slow.size == 8 and loop.stable and loop.marginal == 0
    np.testing.assert_allclose(sorted_modes(slow), sorted_modes(design), rtol=2e-3, atol=1e-3)


def test_oracle_linearisation_matches_its_hand_written_linear_model() -> None:
    """ta_pd + PI loop: the eigenvalues equal those of its linear model written out here.

    δq̈ = M⁻¹(K_N δI − ∂g δq − B δq̇), L δİ = δu − R δI − K_E δq̇,
    δu = K_Pc(δI_d − δI) + K_Ic δξ + K̂_E δq̇, δξ̇ = δI_d − δI,
    δI_d = K_N⁻¹(−Jᵀ K_p J δq − K_d δq̇ + ∂g δq).
    """
    plant = paper.plant()
    K_p, K_d = np.array([900.0, 600.0]), np.array([70.0, 30.0])
    loop = PICurrentLoop(proportional=[200.0, 150.0], integral=[800.0, 500.0], back_emf=[9.0, 7.0])
    controller = TakegakiArimotoPD(
        plant, paper.TARGET, TakegakiArimotoGains(K_p, K_d), loop, saturation=Tanh()
    )
    q = goal()
    M, J, G = plant.arm.mass_matrix(q), plant.arm.jacobian(q), gravity_stiffness(plant, q)
    act = plant.actuators
    K_N, L, R, K_E = act.torque_constant, act.inductance, act.resistance, act.back_emf
    B = plant.damping
    inverse = np.linalg.inv(M)
    dI_d_dq = (-J.T @ np.diag(K_p) @ J + G) / K_N[:, None]
    dI_d_dqd = -np.diag(K_d / K_N)
    Z, E = np.zeros((2, 2)), np.eye(2)
    P, KI, KEh = np.diag(loop.proportional), np.diag(loop.integral), np.diag(loop.back_emf)
    du_dq = P @ dI_d_dq
    du_dqd = P @ dI_d_dqd + KEh
    du_dI = -P
    system = np.block(
        [
            [Z, E, Z, Z],
            [-inverse @ G, -inverse @ B, inverse @ np.diag(K_N), Z],
            [
                du_dq / L[:, None],
                (du_dqd - np.diag(K_E)) / L[:, None],
                (du_dI - np.diag(R)) / L[:, None],
                KI / L[:, None],
            ],
            [dI_d_dq, dI_d_dqd, -E, Z],
        ]
    )
    linearised = linearise_closed_loop(plant, controller, paper.initial_joints())
    np.testing.assert_allclose(linearised.state[:2], q, atol=1e-9)
    mine = np.array([mode.eigenvalue for mode in linearised.modes])
    np.testing.assert_allclose(
        sorted_modes(mine), sorted_modes(np.linalg.eigvals(system)), rtol=1e-5, atol=1e-5
    )


def test_spid_rest_is_the_closed_form() -> None:
    """The rest found is SP-ID's closed form.

    v* = 0, K_N I* = g(q*), I_d* = (R + K_D) I*/(R̂ + K_D), z* = −θ̂_K I_d*/K_I.
    """
    plant = paper.plant()
    controller = paper.controller(1).frozen()
    state = closed_loop_equilibrium(plant, controller, paper.initial_joints())
    n = 2
    q, qd, current = state[:n], state[n : 2 * n], state[2 * n : 3 * n]
    blocks = controller.unpack_state(state[3 * n :])
    act = plant.actuators
    estimates = paper.estimates(1)
    K_D, K_I = paper.GAINS["K_D"], paper.GAINS["K_I"]
    np.testing.assert_allclose(plant.arm.position(q), paper.TARGET, atol=1e-9)
    np.testing.assert_array_equal(qd, 0.0)
    np.testing.assert_allclose(current, plant.arm.gravity_torque(q) / act.torque_constant)
    desired = (act.resistance + K_D) * current / (estimates.theta_R + K_D)
    np.testing.assert_allclose(blocks.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(blocks.z, -estimates.theta_K * desired / K_I, rtol=1e-9)
    np.testing.assert_array_equal(blocks.theta_J, estimates.theta_J)  # frozen: untouched


def test_dynamic_states_leave_out_the_frozen_estimates() -> None:
    """SP-ID frozen: v, z are dynamic (indices 0..2n−1); its six estimates are constants."""
    plant = paper.plant()
    assert dynamic_states(plant, paper.controller(1).frozen()) == (0, 1, 2, 3)


@pytest.mark.parametrize(("alpha", "stable"), [(5.0, True), (20.0, False)])
def test_paper_alpha_is_stable_and_alpha_20_is_not(alpha: float, stable: bool) -> None:
    """Paper case 1 is locally stable with α = 5; α = 20 (Λ = 12) gives a growing mode."""
    loop = linearise_closed_loop(
        paper.plant(), paper.controller(1, alpha=alpha), paper.initial_joints()
    )
    assert loop.stable is stable
    assert (loop.slowest.rate > 0.0) is stable


def test_redundant_arm_counts_its_self_motions_as_marginal() -> None:
    """A Panda (n = 7, m = 3) has n − m = 4 zero eigenvalues, counted apart from the modes."""
    r = rig("panda")
    gains = replace(r.gains, K_D=np.full(7, 50.0))
    controller = SPIDController(r.regressor, r.target, gains, r.estimates, r.bounds)
    plant = RLEDPlant(
        r.arm,
        Actuators(
            inductance=r.plant.actuators.inductance,
            resistance=r.plant.actuators.resistance,
            back_emf=r.plant.actuators.back_emf,
            torque_constant=r.plant.actuators.torque_constant,
        ),
        np.full(7, 0.7),
    )
    loop = linearise_closed_loop(plant, controller, np.full(7, 0.2))
    assert loop.marginal == 4
    assert len(loop.modes) == loop.jacobian.shape[0] - 4


def test_a_supply_limit_changes_nothing_at_a_rest_inside_it_and_is_reported_beyond() -> None:
    """A 100 V supply (the rest needs R I* ≈ 64 V on joint 1): the same modes as without one.

    The rest is solved without the clip (its zero slope would stall Gauss-Newton) and checked
    against it; with a 50 V supply the rest is out of reach and the error says so.
    """
    free = linearise_closed_loop(paper.plant(), paper.controller(1), paper.initial_joints())
    actuators = replace(paper.ACTUATORS, voltage_limit=np.array([100.0, 100.0]))
    limited = linearise_closed_loop(
        paper.plant(actuators), paper.controller(1), paper.initial_joints()
    )
    np.testing.assert_allclose(limited.state, free.state, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(limited.jacobian, free.jacobian, rtol=1e-7, atol=1e-6)
    short = replace(paper.ACTUATORS, voltage_limit=np.array([50.0, 50.0]))
    with pytest.raises(EquilibriumNotFoundError, match="beyond the supply"):
        linearise_closed_loop(paper.plant(short), paper.controller(1), paper.initial_joints())
