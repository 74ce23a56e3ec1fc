"""The plain reference forms are the oracle of the SP-ID law's step, batch and compiled forms.

:func:`~rled_control.controllers.spid.reference.spid_reference` (and, for step 1 alone,
:func:`~rled_control.controllers.desired_current.reference.desired_current_reference`) write
the paper's equations (9)-(15), (36)-(40) once, plainly, at one sample. At seeded random
states of the paper arm and of a Panda (n = 7), with and without adaptation, with the paper's
law and with its extensions on (composite Γ, joint-limit barrier), and with estimates on their
bounds (projection active), the optimised ``step``, the vectorised ``evaluate_many`` and the
compiled kernel's controller step must give what the reference gives.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rled_control.compiled import build
from rled_control.compiled.describe import describe_loop
from rled_control.compiled.loop import CompiledLoop
from rled_control.controllers import SPIDController
from rled_control.controllers.desired_current.reference import desired_current_reference
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.spid.reference import spid_reference
from rled_control.errors import CompiledBackendUnavailableError
from rled_control.plant.rled_plant import Measurement
from tests.test_spid import RIGS, Rig, random_samples, rig

#: The law as the paper writes it, and with both extensions on.
FORMS = ("paper", "extended")


def _controller(r: Rig, adapt: bool, form: str) -> SPIDController:
    """The rig's controller; ``extended``: composite Γ > 0 and a barrier that samples reach."""
    if form == "paper":
        return r.controller(adapt=adapt)
    n, m = r.arm.n, r.regressor.m
    gains = dataclasses.replace(r.gains, Gamma=np.linspace(0.5, 2.0, m))
    barrier = LimitAvoidance(  # zones [1.1, 1.4] and [-1.4, -1.1]: random q in ±1.5 enter them
        lower=np.full(n, -1.4),
        upper=np.full(n, 1.4),
        width=np.full(n, 0.3),
        strength=np.linspace(2.0, 6.0, n),
    )
    return SPIDController(
        r.regressor,
        r.target,
        gains,
        r.estimates,
        r.bounds,
        adapt=adapt,
        limit_avoidance=barrier,
    )


def _samples(r: Rig, controller: SPIDController) -> tuple[list[Measurement], np.ndarray]:
    """Seeded measurements and states, some with θ̂_J on a bound and θ̂_K on its floor."""
    samples = list(random_samples(r, controller, 12, seed=11))
    states = np.array([xc for _, _, xc in samples])
    n, l = r.arm.n, r.regressor.l  # noqa: E741 (the paper's symbol)
    theta_J = slice(2 * n, 2 * n + l)
    states[::3, theta_J] = r.bounds.theta_J_max
    states[1::3, theta_J] = r.bounds.theta_J_min
    states[::4, theta_J.stop] = r.bounds.theta_K_min
    return [m for _, m, _ in samples], states


def _assert_same(got: object, expected: object, fields: tuple[str, ...], where: str) -> None:
    for field in fields:
        np.testing.assert_allclose(
            getattr(got, field),
            getattr(expected, field),
            rtol=1e-10,
            atol=1e-9,
            err_msg=f"{field} ({where})",
        )


OUTPUTS = ("voltage", "state_derivative", "desired_current", "desired_current_rate")


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("adapt", [True, False])
@pytest.mark.parametrize("name", RIGS)
def test_step_and_batch_forms_agree_with_the_reference(name: str, adapt: bool, form: str) -> None:
    """step() and evaluate_many() give the reference's u, ξ̇, I_d, İ_d, e and y."""
    r = rig(name)
    controller = _controller(r, adapt, form)
    measurements, states = _samples(r, controller)
    if form == "extended":  # the barrier and the composite term are really exercised
        assert controller.desired_current_law.composite == adapt
        assert any(controller.limit_avoidance.inside_zone(m.q) for m in measurements)  # type: ignore[union-attr]
    batch = controller.evaluate_many(
        np.array([m.X for m in measurements]),
        np.array([m.q for m in measurements]),
        np.array([m.qd for m in measurements]),
        np.array([m.I for m in measurements]),
        states,
    )
    fields = (*OUTPUTS, "error", "y")
    for i, measurement in enumerate(measurements):
        expected = spid_reference(controller, measurement, states[i])
        _assert_same(controller.step(measurement, states[i]), expected, fields, f"step {i}")
        row = type(batch)(*(value[i] for value in batch))
        _assert_same(row, expected, fields, f"batch {i}")


@pytest.mark.parametrize("name", RIGS)
def test_step_one_reference_rate_is_the_derivative_of_its_current(name: str) -> None:
    """The reference's İ_d is dI_d/dt along (q̇, Ĵq̇, v̇, y, θ̂̇_J, θ̂̇_K): a central difference.

    Checks the reference itself by another algorithm (its I_d differenced along the believed
    flow), so the oracle's İ_d is not only the law's formula written twice.
    """
    r = rig(name)
    controller = _controller(r, True, "extended")
    law = controller.desired_current_law
    measurements, states = _samples(r, controller)
    h = 1e-6
    interior = [i for i in range(len(states)) if i % 3 == 2 and i % 4 != 0]  # θ̂ off bounds
    for measurement, state in ((measurements[i], states[i]) for i in interior):
        blocks = controller.unpack_state(state)
        X, q, qd = measurement.X, measurement.q, measurement.qd
        head = (blocks.v, blocks.z, blocks.theta_J, blocks.theta_K)
        now = desired_current_reference(law, X, q, qd, *head)
        J_hat = r.regressor.jacobian(
            q, np.clip(blocks.theta_J, r.bounds.theta_J_min, r.bounds.theta_J_max)
        )
        rates = (now.v_dot, now.y, now.theta_J_dot, now.theta_K_dot)

        forward, backward = (
            desired_current_reference(
                law,
                X + sign * h * (J_hat @ qd),
                q + sign * h * qd,
                qd,
                *(x + sign * h * dx for x, dx in zip(head, rates, strict=True)),
            ).desired_current
            for sign in (1.0, -1.0)
        )
        numeric = (forward - backward) / (2.0 * h)
        np.testing.assert_allclose(now.desired_current_rate, numeric, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("form", FORMS)
@pytest.mark.parametrize("name", RIGS)
def test_compiled_controller_step_agrees_with_the_reference(name: str, form: str) -> None:
    """The compiled kernel's controller step gives the reference's u, ξ̇, I_d and İ_d.

    Skipped (with the reason) only where no C++ toolchain exists, as the kernel's own tests.
    """
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    module, _ = build.load_kernel()
    r = rig(name)
    controller = _controller(r, True, form)
    loop = CompiledLoop(module, describe_loop(r.plant, controller))
    measurements, states = _samples(r, controller)
    for i, measurement in enumerate(measurements):
        expected = spid_reference(controller, measurement, states[i])
        _assert_same(loop.step(measurement, states[i]), expected, OUTPUTS, f"compiled {i}")
