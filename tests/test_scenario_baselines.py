"""The baselines in scenarios: registered, their sections checked with paths, their rules, runs.

Every registered type runs from a config file, from the command line and from Python; the
rules that derive a baseline's section from an SP-ID scenario are checked against what they
promise (SP-ID's step 1, the current-loop bandwidth (R̂ + K_D)/L̂, the oracle's damping and its
stiffest well-damped K_p, computed here from a hand-written linear model).
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import yaml

from rled_control.arm.ik import inverse_kinematics
from rled_control.config.registry import DEFAULT_CONTROLLER, UnknownControllerError
from rled_control.controllers import (
    BUILT_IN,
)
from rled_control.design.from_arm import scenario_from_arm
from rled_control.errors import ConfigError
from rled_control.scenario import (
    Scenario,
    controller_type,
    controller_types,
    load_scenario,
    scenario_for,
    simulate,
)
from tests.test_cli_run import run_cli
from tests.test_spid import FORBIDDEN, _reachable

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
#: The built-in controllers, as rled_control.controllers lists them (the one list).
NAMES = tuple(entry.name for entry in BUILT_IN)


@cache
def case1() -> Scenario:
    """Paper case 1, loaded and checked."""
    return load_scenario(CASE1)


@cache
def derived(name: str) -> Scenario:
    """Paper case 1 with controller ``name`` by its rule."""
    return scenario_for(case1(), name)


def write_config(tmp_path: Path, scenario: Scenario, horizon: float = 0.5) -> Path:
    """The scenario as a YAML file (short horizon) in ``tmp_path``."""
    path = tmp_path / f"{scenario.name}.yaml"
    path.write_text(scenario.model_copy(update={"horizon": horizon}).to_yaml(base_dir=tmp_path))
    return path


def test_the_registry_lists_the_built_in_controllers_and_one_oracle() -> None:
    """The built-in list is registered in its order, SP-ID first; only ta_pd reads the truth."""
    assert [entry.name for entry in controller_types()] == list(NAMES)
    assert NAMES[0] == DEFAULT_CONTROLLER and "ta_pd" in NAMES
    assert [entry.name for entry in controller_types() if entry.reads_true_model] == ["ta_pd"]
    assert "ORACLE" in controller_type("ta_pd").summary
    assert all(entry.from_spid is not None for entry in controller_types())


@pytest.mark.parametrize("name", NAMES[1:])
def test_each_baseline_runs_from_a_config_and_from_python(name: str, tmp_path: Path) -> None:
    """The derived scenario's YAML loads back equal, builds the baseline, and simulates.

    The controller is its own package's law; only a type that declares ``reads_true_model``
    (the oracle) reaches the true model.
    """
    path = write_config(tmp_path, derived(name))
    scenario = load_scenario(path)
    assert scenario.controller.type == name
    resolved = scenario.resolve()
    controller = resolved.controller()
    entry = controller_type(name)
    package = entry.section.__module__.rsplit(".", 1)[0]  # rled_control.controllers.NAME
    assert type(controller).__module__.startswith(package + ".") and controller.name == name
    reaches = any(isinstance(obj, FORBIDDEN) for obj in _reachable(controller))
    assert reaches == entry.reads_true_model
    result = simulate(resolved, progress=False)
    assert result.record.controller.type == name and not result.truncated
    assert result.error_norm[-1] < result.error_norm[0]  # it moves towards the target
    assert sorted(result.estimates) == sorted(info.name for info in controller.estimate_info)


@pytest.mark.parametrize("name", NAMES[1:])
def test_each_baseline_runs_from_the_command_line(name: str, tmp_path: Path) -> None:
    """``rled-control run FILE`` and ``run CONFIG --controller NAME`` write its summary."""
    out = tmp_path / "from_file"
    code, _, stderr = run_cli(
        "run",
        str(write_config(tmp_path, derived(name))),
        "--out",
        str(out),
        "--no-progress",
        "--no-figures",
    )
    assert code in (0, 3), stderr  # 3: not within 1 mm after the short horizon
    assert json.loads((out / "summary.json").read_text())["controller"] == name
    again = tmp_path / "flag"
    code, _, stderr = run_cli(
        "run",
        str(CASE1),
        "--controller",
        name,
        "--horizon",
        "0.5",
        "--out",
        str(again),
        "--no-progress",
        "--no-figures",
    )
    assert code in (0, 3), stderr
    summary = json.loads((again / "summary.json").read_text())
    assert summary["controller"] == name
    written = yaml.safe_load((again / "scenario.yaml").read_text())
    assert written["controller"]["type"] == name


def test_cascade_rules_copy_spid_step_one_and_its_current_bandwidth() -> None:
    """Both cascades get SP-ID's step-1 gains, estimates, bounds and saturation; ω_c = (R̂+K_D)/L̂."""
    spid = case1().resolve().controller_settings
    expected_bandwidth = (spid.estimates.theta_R + spid.gains.K_D) / spid.estimates.theta_L
    for name in ("adaptive_jacobian_cascade", "approximate_jacobian"):
        settings = derived(name).resolve().controller_settings
        for key in ("k_p", "K_v", "K_I", "Lambda", "alpha"):
            np.testing.assert_allclose(getattr(settings.gains, key), getattr(spid.gains, key))
        np.testing.assert_allclose(settings.theta_J, spid.estimates.theta_J)
        np.testing.assert_allclose(settings.theta_K, spid.estimates.theta_K)
        np.testing.assert_allclose(settings.current_loop.bandwidth, expected_bandwidth)
        np.testing.assert_allclose(
            settings.current_loop.proportional, expected_bandwidth * spid.estimates.theta_L
        )
        np.testing.assert_allclose(settings.current_loop.back_emf, spid.estimates.theta_KE)
        assert settings.saturation == spid.saturation
    adaptive = derived("adaptive_jacobian_cascade").resolve().controller_settings
    np.testing.assert_allclose(adaptive.gains.L_1, spid.gains.L_1)
    np.testing.assert_allclose(adaptive.bounds.theta_J_max, spid.bounds.theta_J_max)
    assert derived("approximate_jacobian").resolve().controller_settings.gains.L_1 is None


def test_oracle_rule_gives_spid_damping_and_its_weakest_rate() -> None:
    """The oracle's rule: K_d = K_v/Λ, and K_p matching SP-ID's weakest quasi-static rate.

    For the paper's scalar gains K_p = k_p + αD; on an arm with per-joint D the oracle's
    rate K_p λ_min[J D⁻¹ Jᵀ] at q* equals SP-ID's λ_min[J (α + k_p D⁻¹) Jᵀ].
    """
    resolved = case1().resolve()
    spid = resolved.controller_settings
    oracle = derived("ta_pd").resolve().controller_settings
    damping = spid.gains.K_v / spid.gains.Lambda
    np.testing.assert_allclose(oracle.gains.K_d, damping)
    np.testing.assert_allclose(oracle.gains.K_p, spid.gains.k_p + spid.gains.alpha * damping[0])
    assert oracle.saturation == spid.saturation

    arm = resolved.arm
    per_joint = scenario_from_arm(arm, [0.5, 0.55], kinematic_error=0.2, seed=2)
    spid = per_joint.resolve().controller_settings
    damping = np.asarray(spid.gains.K_v) / np.asarray(spid.gains.Lambda)
    assert not np.allclose(damping[0], damping[1])  # the default rules give per-joint D
    oracle = scenario_for(per_joint, "ta_pd").resolve().controller_settings
    q0 = per_joint.resolve().q0
    goal = inverse_kinematics(arm, np.array([0.5, 0.55]), seed=q0).q
    J = arm.jacobian(goal)
    spid_rate = np.linalg.eigvalsh(J @ np.diag(spid.gains.alpha + spid.gains.k_p / damping) @ J.T)[
        0
    ]
    oracle_rate = (
        float(np.asarray(oracle.gains.K_p)[0])
        * np.linalg.eigvalsh(J @ np.diag(1 / damping) @ J.T)[0]
    )
    assert oracle_rate == pytest.approx(spid_rate, rel=1e-9)
    assert oracle.limit_avoidance is not None  # SP-ID's barrier, as the rule says


def test_baseline_sections_name_their_errors(tmp_path: Path) -> None:
    """Wrong lengths, missing and unknown keys name the path inside the baseline's section."""
    data = yaml.safe_load(derived("ta_pd").to_yaml())
    data["controller"]["gains"]["K_p"] = [1.0, 2.0, 3.0]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="expected 2 values") as error:
        load_scenario(path)
    assert error.value.path == "controller.gains.K_p"

    data = yaml.safe_load(derived("approximate_jacobian").to_yaml())
    data["controller"]["bounds"] = {"theta_J_min": [0, 0, 0], "theta_J_max": [1, 1, 1]}
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="unknown key 'bounds'; valid keys") as error:
        load_scenario(path)
    assert error.value.path == "controller.bounds"

    data = yaml.safe_load(derived("adaptive_jacobian_cascade").to_yaml())
    del data["controller"]["gains"]["L_1"]
    data["controller"]["current_loop"]["bandwidth"] = [1.0, 2.0, 3.0]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    assert error.value.path == "controller.gains.L_1" and "missing" in error.value.message
    data["controller"]["gains"]["L_1"] = 1.0
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="expected 2 values") as error:
        load_scenario(path)
    assert error.value.path == "controller.current_loop.bandwidth"

    data = yaml.safe_load(derived("adaptive_jacobian_cascade").to_yaml())
    data["controller"]["estimates"]["theta_J"]["joint2.x"] = 5.0  # outside bounds [0.1, 1]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="do not contain the initial estimate") as error:
        load_scenario(path)
    assert error.value.path == "controller.bounds.theta_J_max['joint2.x']"


def test_scenario_for_refuses_what_it_cannot_derive() -> None:
    """An unknown type lists the registered ones; a non-SP-ID base has no rule to start from."""
    with pytest.raises(UnknownControllerError, match="registered types"):
        scenario_for(case1(), "nope")
    with pytest.raises(ConfigError, match="derived from an SP-ID scenario"):
        scenario_for(derived("ta_pd"), "adaptive_jacobian_cascade")
    assert scenario_for(derived("ta_pd"), "ta_pd") is derived("ta_pd")


def test_from_arm_builds_any_controller_on_the_same_start_and_estimates() -> None:
    """scenario_from_arm(controller=...) shares the SP-ID scenario's plant, start and estimates."""
    arm = case1().resolve().arm
    target = [0.5, 0.55]
    spid = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=3)
    cascade = scenario_from_arm(
        arm,
        target,
        kinematic_error=0.2,
        actuator_error=0.3,
        seed=3,
        controller="approximate_jacobian",
    )
    assert cascade.controller.type == "approximate_jacobian"
    assert cascade.initial_state == spid.initial_state and cascade.actuators == spid.actuators
    assert cascade.controller.estimates.theta_J == spid.controller.estimates.theta_J
    assert cascade.controller.estimates.L_hat == spid.controller.estimates.L_hat


def test_adaptive_cascade_takes_spid_composite_term() -> None:
    """With the composite term on (the any-arm default), the adaptive cascade gets SP-ID's Γ."""
    arm = case1().resolve().arm
    target = [0.5, 0.55]
    spid = scenario_from_arm(arm, target, kinematic_error=0.2, actuator_error=0.3, seed=3)
    gamma = spid.resolve().controller_settings.gains.Gamma
    assert np.all(np.asarray(gamma) > 0)
    cascade = scenario_for(spid, "adaptive_jacobian_cascade").resolve()
    np.testing.assert_allclose(cascade.controller_settings.gains.Gamma, gamma)
    assert cascade.controller().desired_current_law.composite
    frozen = scenario_for(spid, "approximate_jacobian").resolve().controller_settings
    assert not np.any(np.asarray(frozen.gains.Gamma) > 0)
