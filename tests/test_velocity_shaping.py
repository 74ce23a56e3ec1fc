"""The metric-shaped velocity reference (DESIGN.md section 13) against its oracle and its argument.

The step, batch and compiled forms of the law with a
:class:`~rled_control.controllers.parts.velocity_shaping.VelocityShaping` must equal the oracle
(:func:`~rled_control.controllers.spid.reference.spid_reference`, which writes p_S with W
inverted) at seeded random states of the paper arm and of a Panda, inside and outside the
barrier's zones, with the governor active; the neutral shaping (ν = 0, c_g = 0, ω̄ = ∞) must be
the paper's law to the bit; dV/dt along the right-hand side must be −W plus the named terms
with the shaping on; a closed-loop run with it on must converge.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from rled_control.compiled import build
from rled_control.compiled.describe import describe_loop
from rled_control.compiled.loop import CompiledLoop
from rled_control.controllers import SPIDController
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
from rled_control.controllers.spid.reference import spid_reference
from rled_control.errors import CompiledBackendUnavailableError, InvalidParameterError
from tests.test_spid import RIGS, Rig, random_samples, rig

CONFIGS = Path(__file__).resolve().parent.parent / "configs"
#: ν = 1, a joint-limit weight and a governor that the random states' ‖d‖ reach.
SHAPING = VelocityShaping(nu=1.0, damping=0.1, scale=0.5, metric_gain=20.0, speed_limit=0.5)
NEUTRAL = VelocityShaping(nu=0.0, damping=0.0, scale=1.0, metric_gain=0.0, speed_limit=math.inf)
OUTPUTS = ("voltage", "state_derivative", "desired_current", "desired_current_rate")


def _controller(r: Rig, shaping: VelocityShaping | None, adapt: bool = True) -> SPIDController:
    n, m = r.arm.n, r.regressor.m
    barrier = LimitAvoidance(  # zones [1.1, 1.4] and [-1.4, -1.1]: random q in ±1.5 enter them
        lower=np.full(n, -1.4),
        upper=np.full(n, 1.4),
        width=np.full(n, 0.3),
        strength=np.linspace(2.0, 6.0, n),
    )
    return SPIDController(
        r.regressor,
        r.target,
        dataclasses.replace(r.gains, Gamma=np.linspace(0.5, 2.0, m)),
        r.estimates,
        r.bounds,
        adapt=adapt,
        limit_avoidance=barrier,
        velocity_shaping=shaping,
    )


def _samples(r: Rig, controller: SPIDController) -> tuple[list[Any], np.ndarray]:
    samples = list(random_samples(r, controller, 10, seed=5))
    return [m for _, m, _ in samples], np.array([xc for _, _, xc in samples])


def _kernel() -> Any:
    try:
        build.toolchain()
    except CompiledBackendUnavailableError as error:
        pytest.skip(f"no toolchain for the compiled kernel: {error.reason}")
    module, _ = build.load_kernel()
    return module


@pytest.mark.parametrize("name", RIGS)
def test_step_batch_and_kernel_equal_the_oracle(name: str) -> None:
    """step(), evaluate_many() and the kernel's step give the oracle's u, ξ̇, I_d, İ_d, y.

    The states enter the barrier's zones (Ĝ ≠ I) and leave them, and the governor acts
    (ϱ < 1 at every state); the shaping changes y by far more than the tolerance.
    """
    r = rig(name)
    controller = _controller(r, SHAPING)
    plain = _controller(r, None)
    measurements, states = _samples(r, controller)
    barrier = controller.limit_avoidance
    assert barrier is not None
    inside = [barrier.inside_zone(m.q) for m in measurements]
    assert any(inside) and not all(inside)
    batch = controller.evaluate_many(
        *(np.array([getattr(m, k) for m in measurements]) for k in ("X", "q", "qd", "I")), states
    )
    loop = CompiledLoop(_kernel(), describe_loop(r.plant, controller))
    for i, measurement in enumerate(measurements):
        expected = spid_reference(controller, measurement, states[i])
        assert np.max(np.abs(expected.y - plain.step(measurement, states[i]).y)) > 1e-3
        row = type(batch)(*(value[i] for value in batch))
        for got, where in ((controller.step(measurement, states[i]), "step"), (row, "batch")):
            for field in (*OUTPUTS, "y"):
                np.testing.assert_allclose(
                    getattr(got, field),
                    getattr(expected, field),
                    rtol=1e-10,
                    atol=1e-9,
                    err_msg=f"{field} ({where} {i})",
                )
        compiled = loop.step(measurement, states[i])
        for field in OUTPUTS:
            np.testing.assert_allclose(
                getattr(compiled, field),
                getattr(expected, field),
                rtol=1e-10,
                atol=1e-9,
                err_msg=f"{field} (compiled {i})",
            )


def test_governor_bounds_the_reference_speed() -> None:
    """α‖ϱ d‖ < ω̄ at every state, and ϱ d → d as ω̄ → ∞ (the governor's two properties)."""
    r = rig("panda")
    rng = np.random.default_rng(3)
    alpha = float(r.gains.alpha)
    for _ in range(20):
        q = rng.uniform(-1.5, 1.5, r.arm.n)
        J = r.regressor.jacobian(q, r.estimates.theta_J)
        s = np.tanh(rng.normal(size=r.regressor.m))
        governed = SHAPING.shaped(J, s, None, alpha) + J.T @ s  # ϱ d
        free = dataclasses.replace(SHAPING, speed_limit=math.inf).shaped(J, s, None, alpha)
        d = free + J.T @ s
        assert alpha * np.linalg.norm(governed) < SHAPING.speed_limit
        np.testing.assert_allclose(
            governed, d / math.sqrt(1.0 + (alpha * np.linalg.norm(d) / 0.5) ** 2), rtol=1e-12
        )


@pytest.mark.parametrize("name", RIGS)
def test_the_neutral_shaping_is_the_paper_law_to_the_bit(name: str) -> None:
    """ν = 0, c_g = 0, ω̄ = ∞: p_S = 0 exactly; step, batch and kernel equal to the bit."""
    r = rig(name)
    shaped, plain = _controller(r, NEUTRAL), _controller(r, None)
    measurements, states = _samples(r, shaped)
    loops = [CompiledLoop(_kernel(), describe_loop(r.plant, c)) for c in (shaped, plain)]
    columns = [np.array([getattr(m, k) for m in measurements]) for k in ("X", "q", "qd", "I")]
    batches = [c.evaluate_many(*columns, states) for c in (shaped, plain)]
    for field in batches[0]._fields:
        a, b = getattr(batches[0], field), getattr(batches[1], field)
        assert np.array_equal(a, b), field
    for i, measurement in enumerate(measurements):
        pairs = [(c.step(measurement, states[i]) for c in (shaped, plain))]
        pairs.append(tuple(loop.step(measurement, states[i]) for loop in loops))
        for got, expected in pairs:
            for field in OUTPUTS:
                assert np.array_equal(getattr(got, field), getattr(expected, field)), field


def _paper_with(shaping: dict[str, Any] | None, mode: str, backend: str) -> Any:
    from rled_control.scenario import Scenario, load_scenario

    data = yaml.safe_load(load_scenario(CONFIGS / "paper_case1.yaml").to_yaml())
    data["simulation"].update({"mode": mode, "backend": backend})
    data["horizon"] = 0.4
    if shaping is not None:
        data["controller"]["velocity_shaping"] = shaping
    return Scenario.from_yaml_text(yaml.safe_dump(data))


@pytest.mark.parametrize("backend", ["python", "compiled"])
@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_paper_run_with_the_neutral_section_is_the_paper_run(mode: str, backend: str) -> None:
    """Paper case 1 with ``velocity_shaping: {nu: 0, scale: 1}`` runs bit for bit as without.

    And without the section the scenario's YAML has no key (the paper YAML unchanged).
    """
    from rled_control.scenario.running import simulate

    if backend == "compiled":
        _kernel()
    plain = _paper_with(None, mode, backend)
    assert "velocity_shaping" not in yaml.safe_load(plain.to_yaml())["controller"]
    neutral = _paper_with({"nu": 0.0, "scale": 1.0}, mode, backend)
    runs = [simulate(s, progress=False) for s in (plain, neutral)]
    assert runs[0].record.backend.name == runs[1].record.backend.name == backend
    for field in ("q", "qd", "I", "u"):
        assert np.array_equal(getattr(runs[0], field), getattr(runs[1], field)), field


def test_section_errors_name_their_field() -> None:
    """A bad section is refused at its path: ν outside [0, 1], λ = 0 with ν = 1."""
    with pytest.raises(ValueError, match=r"velocity_shaping\.nu"):
        _paper_with({"nu": 1.5, "scale": 1.0}, "sampled", "python").resolve()
    with pytest.raises(ValueError, match=r"velocity_shaping\.damping"):
        _paper_with({"nu": 1.0, "scale": 1.0}, "sampled", "python").resolve()
    with pytest.raises(InvalidParameterError, match="speed_limit"):
        VelocityShaping(scale=1.0, speed_limit=0.0)


def _paper_controller(shaping: VelocityShaping | None, torque_adaptation: str = "paper") -> Any:
    """Paper case 1's resolved scenario and its SP-ID with a barrier and ``shaping``."""
    from rled_control.scenario.loading import load_scenario

    resolved = load_scenario(CONFIGS / "paper_case1.yaml").resolve()
    settings = resolved.controller_settings
    barrier = LimitAvoidance(  # zones the states below enter (q0 ± 0.4)
        lower=np.array([-0.5, -0.5]),
        upper=np.array([1.4, 1.6]),
        width=np.array([0.5, 0.5]),
        strength=np.array([2.0, 3.0]),
    )
    controller = SPIDController(
        resolved.regressor,
        resolved.target,
        settings.gains,
        settings.estimates,
        settings.bounds,
        saturation=settings.saturation,
        limit_avoidance=barrier,
        torque_adaptation=torque_adaptation,
        velocity_shaping=shaping,
    )
    return resolved, controller


def _scale(resolved: Any) -> float:
    """The scale c: σ_max(Ĵ)² at the start on the believed model."""
    q = resolved.q0
    J = resolved.regressor.jacobian(q, resolved.controller_settings.estimates.theta_J)
    return float(np.linalg.svd(J, compute_uv=False)[0] ** 2)


@pytest.mark.parametrize("torque_adaptation", ["paper", "complete"])
def test_dV_dt_is_minus_W_plus_the_named_terms_with_the_shaping(torque_adaptation: str) -> None:
    """At seeded states: dV₁/dt, dV₂/dt along the RHS = −W + named terms (shaping's included).

    And each shaping term is needed: without it, or with its sign flipped, a residual far above
    round-off remains.
    """
    from rled_control.analysis.along_run import along_run

    resolved, _ = _paper_controller(None)
    shaping = dataclasses.replace(SHAPING, scale=_scale(resolved), speed_limit=2.0)
    resolved, controller = _paper_controller(shaping, torque_adaptation)
    plant = resolved.plant()
    rng = np.random.default_rng(7)
    n = plant.n
    rows = []
    for _ in range(6):
        q = np.asarray(resolved.q0) + rng.uniform(-0.4, 0.4, n)
        x_plant = plant.pack_state(q, rng.uniform(-1.0, 1.0, n), rng.uniform(-2.0, 2.0, n))
        x_controller = controller.initial_state()
        x_controller[: 2 * n] = rng.uniform(-0.5, 0.5, 2 * n)
        rows.append(np.concatenate((x_plant, x_controller)))
    states = np.array(rows)
    run = along_run(plant, controller, resolved.theta_J_true, np.arange(6.0), states)
    assert run.shaping and "shaping" in run.V1_terms and "shaping_current" in run.V2_terms
    assert run.residual(*run.V2_terms) < 1e-8
    assert run.residual(*run.V1_terms, function="V1") < 1e-8
    for name, function in (("shaping", "V1"), ("shaping_current", "V2")):
        terms = run.V1_terms if function == "V1" else run.V2_terms
        rest = tuple(t for t in terms if t != name)
        assert run.residual(*rest, function=function) > 1e-4, name
        flipped = dataclasses.replace(run, terms={**run.terms, name: -run.terms[name]})
        assert flipped.residual(*terms, function=function) > 1e-4, name
    assert "velocity shaping (DESIGN.md section 13)" in run.format()


def test_closed_loop_with_the_shaping_converges() -> None:
    """Paper case 1 with ν = 1, a joint-limit weight and a governor reaches 1 mm (compiled)."""
    from rled_control.scenario.running import simulate

    _kernel()
    resolved, _ = _paper_controller(None)
    shaping = {"nu": 1.0, "damping": 0.05, "scale": _scale(resolved), "speed_limit": 3.0}
    scenario = _paper_with(shaping, "sampled", "compiled")
    data = yaml.safe_load(scenario.to_yaml())
    data["horizon"] = 10.0
    result = simulate(type(scenario).from_yaml_text(yaml.safe_dump(data)), progress=False)
    assert result.record is not None and result.record.backend is not None
    assert result.record.backend.name == "compiled"
    error = np.linalg.norm(result.e, axis=1)
    assert error[-1] < 1e-3
