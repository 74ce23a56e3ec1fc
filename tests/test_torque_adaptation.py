"""The opt-in θ̂_K law (13c) ``torque_adaptation="complete"`` (DESIGN.md section 11).

Checked here: the compiled kernel refuses the option with its reason (the Python path runs it), the
scenario key, the option's validation and that the controller's derived laws keep it. Its Lyapunov
identity V̇₂ = −W₂ + (item 3) along runs is in tests/test_lyapunov.py; that the default is the
paper's (13) exactly is checked against the hand-written reference of the law in
tests/test_spid_reference.py.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from rled_control.compiled.selection import choose_backend
from rled_control.controllers.spid import SPIDController
from rled_control.errors import CompiledBackendUnavailableError, ConfigError, InvalidParameterError
from rled_control.scenario.loading import load_scenario, scenario_from_data
from rled_control.simulation import run_closed_loop

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"


def _complete(config: str = "paper_case1.yaml") -> tuple[object, SPIDController]:
    resolved = load_scenario(CONFIGS / config).resolve()
    settings = dataclasses.replace(resolved.controller_settings, torque_adaptation="complete")
    return resolved, resolved.controller_type.build(settings, _inputs(resolved))


def _inputs(resolved: object) -> object:
    from rled_control.scenario.resolution import _inputs as inputs

    return inputs(
        resolved.controller_type,  # type: ignore[attr-defined]
        resolved.regressor,  # type: ignore[attr-defined]
        resolved.target,  # type: ignore[attr-defined]
        resolved.plant,  # type: ignore[attr-defined]
    )


def test_kernel_refuses_the_option_with_its_reason() -> None:
    """auto: the Python path with the reason; compiled: an error with the same reason."""
    resolved, controller = _complete()
    plant = resolved.plant()  # type: ignore[attr-defined]
    settings = resolved.simulation  # type: ignore[attr-defined]
    choice = choose_backend(plant, controller, dataclasses.replace(settings, backend="auto"))
    assert choice.loop is None and choice.record.name == "python"
    assert "torque_adaptation = 'complete'" in choice.record.reason
    with pytest.raises(CompiledBackendUnavailableError, match="torque_adaptation"):
        choose_backend(plant, controller, dataclasses.replace(settings, backend="compiled"))
    result = run_closed_loop(plant, controller, resolved.q0, 0.05, settings, progress=False)  # type: ignore[attr-defined]
    assert result.record.backend.name == "python"
    assert result.record.controller.settings["torque_adaptation"] == "complete"


def test_scenario_key_and_validation() -> None:
    """``controller.torque_adaptation: complete`` builds the law; a bad value names its path."""
    data = yaml.safe_load((CONFIGS / "paper_case1.yaml").read_text())
    section = {"type": "spid", "torque_adaptation": "complete"}
    for key in ("gains", "estimates", "bounds", "saturation"):
        section[key] = data.pop(key)
    data["controller"] = section
    data["robot"]["urdf"] = str(CONFIGS / data["robot"]["urdf"])
    controller = scenario_from_data(data).resolve().controller()
    assert isinstance(controller, SPIDController)
    assert controller.torque_adaptation == "complete"
    assert controller.frozen().torque_adaptation == "complete"
    assert controller.retargeted([0.5, 0.5]).torque_adaptation == "complete"
    section["torque_adaptation"] = "inverse"
    with pytest.raises(ConfigError, match="torque_adaptation"):
        scenario_from_data(data).resolve()


def test_controller_rejects_an_unknown_torque_law() -> None:
    """An unknown torque_adaptation is an InvalidParameterError listing the valid ones."""
    resolved = load_scenario(CONFIGS / "paper_case1.yaml").resolve()
    settings = resolved.controller_settings
    with pytest.raises(InvalidParameterError, match="paper.*complete"):
        SPIDController(
            resolved.regressor,
            resolved.target,
            settings.gains,
            settings.estimates,
            settings.bounds,
            torque_adaptation="inverse",
        )


def test_complete_law_rate_is_y_times_desired_current() -> None:
    """(13c): θ̂̇_K = L₂ θ̂_K(0)/k_p · y ⊙ I_d inside the bounds (against the law's outputs)."""
    resolved, controller = _complete("paper_case2.yaml")
    plant = resolved.plant()  # type: ignore[attr-defined]
    rng = np.random.default_rng(4)
    law = controller.desired_current_law
    gains = controller.gains
    for _ in range(5):
        state = plant.pack_state(rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), np.zeros(2))
        xc = controller.initial_state() + 0.1 * rng.normal(size=controller.state_size)
        out = controller.step(plant.measure(state), xc)
        rate = out.state_derivative[law.slices.theta_K]
        theta_K0 = controller.initial_estimates.theta_K
        expected = gains.L_2 * theta_K0 / gains.k_p * out.y * out.desired_current
        np.testing.assert_allclose(rate, expected, rtol=1e-13)
