"""Scenario configs: every invalid config is a ConfigError naming its path; valid ones round-trip.

The bad configs are small edits of ``configs/paper_case1.yaml``, written to a temporary
folder with the URDF path made absolute.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from rled_control.arm.model import ArmModel
from rled_control.errors import ConfigError
from rled_control.scenario import Scenario, load_scenario

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"
PAPER_URDF = REPO / "robots" / "urdf" / "liu_poignet_2link.urdf"


@pytest.fixture(scope="module")
def base_config() -> dict[str, Any]:
    """The paper's case 1 as plain data, with an absolute URDF path."""
    data = yaml.safe_load(CASE1.read_text())
    data["robot"]["urdf"] = str(PAPER_URDF)
    return data


@pytest.fixture(scope="module")
def true_arm() -> ArmModel:
    """The paper's true two-link arm."""
    return ArmModel.from_urdf(PAPER_URDF, tip="tip", task_axes="xy", gravity=(0.0, -9.81, 0.0))


def edited(base: dict[str, Any], edit: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    data = copy.deepcopy(base)
    edit(data)
    return data


def load_edited(
    tmp_path: Path, base: dict[str, Any], edit: Callable[[dict[str, Any]], None]
) -> Scenario:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(edited(base, edit), sort_keys=False))
    return load_scenario(path)


def config_error(
    tmp_path: Path, base: dict[str, Any], edit: Callable[[dict[str, Any]], None]
) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_edited(tmp_path, base, edit)
    return info.value


def _set(*keys: str | int, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        target = data
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value

    return edit


# ---------------------------------------------------------------------------- structure
def test_unknown_key_is_named_with_the_valid_keys(tmp_path: Path, base_config: dict) -> None:
    """An unknown key fails with its dotted path and the section's valid keys."""
    error = config_error(tmp_path, base_config, _set("gains", "K_q", value=3.0))
    assert error.path == "gains.K_q"
    assert "unknown key 'K_q'" in str(error) and "'K_v'" in str(error)
    assert str(error).startswith(str(tmp_path / "scenario.yaml"))


def test_unknown_top_level_section(tmp_path: Path, base_config: dict) -> None:
    """An unknown section name fails at the top level with the list of sections."""
    error = config_error(tmp_path, base_config, _set("gain", value={}))
    assert error.path == "gain"
    assert "'gains'" in str(error)


def test_wrong_type_names_the_key(tmp_path: Path, base_config: dict) -> None:
    """A string where a number is expected fails with the key's path and the bad value."""
    error = config_error(tmp_path, base_config, _set("horizon", value="ten seconds"))
    assert error.path == "horizon"
    assert "expected a number, got 'ten seconds'" in str(error)


@pytest.mark.parametrize("horizon", [1e-300, 5e-7])
def test_a_horizon_below_the_minimum_names_the_key(
    horizon: float, tmp_path: Path, base_config: dict
) -> None:
    """A horizon shorter than MIN_HORIZON fails at 'horizon' saying the least valid one."""
    error = config_error(tmp_path, base_config, _set("horizon", value=horizon))
    assert error.path == "horizon"
    assert f"must be at least 1e-06 s (MIN_HORIZON), got {horizon:g}" in str(error)


def test_wrong_element_type_names_the_index(tmp_path: Path, base_config: dict) -> None:
    """A bad element of a per-joint list fails with the element's index in the path."""
    error = config_error(tmp_path, base_config, _set("gains", "K_v", value=[1000.0, "fast"]))
    assert error.path == "gains.K_v[1]"
    assert "expected a number, got 'fast'" in str(error)


def test_wrong_type_of_a_per_joint_value(tmp_path: Path, base_config: dict) -> None:
    """A mapping where a per-joint value is expected says what is accepted."""
    error = config_error(tmp_path, base_config, _set("gains", "K_v", value={"a": 1}))
    assert error.path == "gains.K_v"
    assert "expected a number (used for every joint) or a list of numbers" in str(error)


def test_wrong_type_of_a_nested_section(tmp_path: Path, base_config: dict) -> None:
    """A list where a section (mapping) is expected fails with the section's path."""
    error = config_error(tmp_path, base_config, _set("simulation", value=[1, 2]))
    assert error.path == "simulation"
    assert "expected a mapping" in str(error)


def test_literal_choice_lists_the_valid_values(tmp_path: Path, base_config: dict) -> None:
    """An unknown simulation mode fails naming the valid modes."""
    error = config_error(tmp_path, base_config, _set("simulation", "mode", value="fast"))
    assert error.path == "simulation.mode"
    assert "'continuous'" in str(error) and "'sampled'" in str(error)


def test_missing_key(tmp_path: Path, base_config: dict) -> None:
    """A missing required key fails with its path."""
    error = config_error(tmp_path, base_config, lambda data: data["robot"].pop("tip"))
    assert error.path == "robot.tip"
    assert "required key is missing" in str(error)


@pytest.mark.parametrize(
    ("keys", "value", "path"),
    [
        (("gains", "k_p"), -200.0, "gains.k_p"),
        (("gains", "K_I"), 0.0, "gains.K_I"),
        (("gains", "K_D"), [300.0, -1.0], "gains.K_D[1]"),
        (("actuators", "R"), [15.0, 0.0], "actuators.R[1]"),
        (("estimates", "L_hat"), -2.5, "estimates.L_hat"),
    ],
)
def test_non_positive_gain_or_constant(
    tmp_path: Path, base_config: dict, keys: tuple[str, ...], value: Any, path: str
) -> None:
    """A zero or negative gain, motor constant or estimate fails naming the entry."""
    error = config_error(tmp_path, base_config, _set(*keys, value=value))
    assert error.path == path
    assert "must be > 0" in str(error)


def test_duplicate_yaml_key_is_an_error(tmp_path: Path) -> None:
    """A key given twice in one mapping fails (PyYAML would silently keep the last)."""
    text = CASE1.read_text().replace("  k_p: 200.0\n", "  k_p: 200.0\n  k_p: 100.0\n")
    with pytest.raises(ConfigError, match="duplicate key 'k_p'"):
        Scenario.from_yaml_text(text, base_dir=CASE1.parent)


def test_noise_requires_sampled_mode(tmp_path: Path, base_config: dict) -> None:
    """Measurement noise in a continuous-time run fails at simulation (noise needs sampling)."""
    error = config_error(
        tmp_path, base_config, _set("simulation", "noise", value={"position_std": 1e-4})
    )
    assert error.path == "simulation"
    assert "mode: sampled" in str(error)


def test_missing_config_file(tmp_path: Path) -> None:
    """A config file that does not exist is a ConfigError naming the file."""
    with pytest.raises(ConfigError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.yaml")


# ---------------------------------------------------------------------------- model-level checks
def test_wrong_number_of_joint_values(tmp_path: Path, base_config: dict) -> None:
    """A per-joint list of the wrong length fails with the expected and given counts."""
    error = config_error(tmp_path, base_config, _set("gains", "K_v", value=[1000.0] * 3))
    assert error.path == "gains.K_v"
    assert "expected 2 values (one per joint" in str(error) and "got 3" in str(error)


def test_wrong_number_of_kinematic_parameters(tmp_path: Path, base_config: dict) -> None:
    """θ̂_J given as a list must have one value per regressor parameter."""
    error = config_error(tmp_path, base_config, _set("estimates", "theta_J", value=[0.5, 0.6]))
    assert error.path == "estimates.theta_J"
    assert "expected 3 values (one per kinematic parameter" in str(error)
    assert "'tip_joint.x'" in str(error)


def test_wrong_number_of_target_coordinates(tmp_path: Path, base_config: dict) -> None:
    """The target must have one coordinate per task axis."""
    error = config_error(tmp_path, base_config, _set("target", value=[0.5, 0.55, 0.0]))
    assert error.path == "target"
    assert "expected 2 values" in str(error) and "got 3" in str(error)


def test_unknown_parameter_name(tmp_path: Path, base_config: dict) -> None:
    """A θ̂_J mapping with an unknown name fails naming it and listing the chain's names."""
    error = config_error(tmp_path, base_config, _set("estimates", "theta_J", "joint3.x", value=0.3))
    assert error.path == "estimates.theta_J['joint3.x']"
    assert "unknown kinematic parameter 'joint3.x'" in str(error)
    assert "'joint2.x'" in str(error)


def test_missing_parameter_name(tmp_path: Path, base_config: dict) -> None:
    """A θ̂_J mapping without every parameter fails naming the missing ones."""
    error = config_error(
        tmp_path, base_config, lambda data: data["estimates"]["theta_J"].pop("tip_joint.y")
    )
    assert error.path == "estimates.theta_J"
    assert "missing kinematic parameters ['tip_joint.y']" in str(error)


def test_bounds_must_contain_the_initial_estimate(tmp_path: Path, base_config: dict) -> None:
    """An upper bound below the initial estimate fails naming that bound and the estimate."""
    error = config_error(
        tmp_path, base_config, _set("bounds", "theta_J_max", "tip_joint.x", value=0.6)
    )
    assert error.path == "bounds.theta_J_max['tip_joint.x']"
    assert "do not contain the initial estimate of 'tip_joint.x'" in str(error)
    assert "estimates.theta_J['tip_joint.x'] = 0.676777 is above theta_J_max = 0.6" in str(error)


def test_lower_bound_above_estimate_in_list_form(tmp_path: Path, base_config: dict) -> None:
    """With bounds as lists, the failing bound is named by its index."""
    error = config_error(
        tmp_path, base_config, _set("bounds", "theta_J_min", value=[0.55, 0.1, -0.5])
    )
    assert error.path == "bounds.theta_J_min[0]"
    assert "is below theta_J_min = 0.55" in str(error)


def test_torque_constant_estimate_below_its_bound(tmp_path: Path, base_config: dict) -> None:
    """θ̂_K(0) below theta_K_min fails (the projection (15) could not start)."""
    error = config_error(tmp_path, base_config, _set("bounds", "theta_K_min", value=20.0))
    assert error.path == "estimates.K_N_hat[0]"
    assert "below bounds.theta_K_min = 20" in str(error)


def test_target_out_of_reach(tmp_path: Path, base_config: dict) -> None:
    """A target beyond the arm's reach is rejected before simulating, with the gap."""
    error = config_error(tmp_path, base_config, _set("target", value=[1.5, 0.32]))
    assert error.path == "target"
    assert "out of reach" in str(error)
    reach = 0.4318 + float(np.hypot(0.4318 + 0.2 * np.cos(np.pi / 6), 0.2 * np.sin(np.pi / 6)))
    gap = float(np.hypot(1.5, 0.32)) - reach
    assert f"{gap:.4g} m away" in str(error)


def test_target_inside_the_inner_hole_is_out_of_reach(tmp_path: Path, base_config: dict) -> None:
    """A target closer to the base than |l1 − l2'| is unreachable as well."""
    error = config_error(tmp_path, base_config, _set("target", value=[0.02, 0.0]))
    assert error.path == "target"


def test_unreachable_initial_position(tmp_path: Path, base_config: dict) -> None:
    """An X0 beyond the reach is rejected naming initial_state.X0."""
    error = config_error(tmp_path, base_config, _set("initial_state", "X0", value=[2.0, 0.0]))
    assert error.path == "initial_state.X0"


def test_unknown_ik_branch_joint(tmp_path: Path, base_config: dict) -> None:
    """An IK branch on a joint that is not in the chain fails listing the moving joints."""
    error = config_error(
        tmp_path,
        base_config,
        _set("initial_state", "ik_branch", value={"joint": "elbow", "sign": "positive"}),
    )
    assert error.path == "initial_state.ik_branch.joint"
    assert "unknown joint 'elbow'" in str(error) and "'joint2'" in str(error)


def test_missing_urdf_file(tmp_path: Path, base_config: dict) -> None:
    """A URDF path that does not exist fails naming robot.urdf and the resolved path."""
    error = config_error(tmp_path, base_config, _set("robot", "urdf", value="no/such.urdf"))
    assert error.path == "robot.urdf"
    assert str(tmp_path / "no" / "such.urdf") in str(error)


def test_unknown_tip_frame(tmp_path: Path, base_config: dict) -> None:
    """An unknown tip frame fails naming robot.tip and listing the frames."""
    error = config_error(tmp_path, base_config, _set("robot", "tip", value="hand"))
    assert error.path == "robot.tip"
    assert "'tip_joint'" in str(error)


def test_unknown_saturation(tmp_path: Path, base_config: dict) -> None:
    """An unknown saturation function fails naming saturation.name and the valid names."""
    error = config_error(tmp_path, base_config, _set("saturation", "name", value="sigmoid"))
    assert error.path == "saturation.name"
    assert "'tanh'" in str(error)


def test_q0_outside_joint_limits(tmp_path: Path, base_config: dict) -> None:
    """A given q0 outside the URDF joint limits fails naming the joint."""

    def edit(data: dict[str, Any]) -> None:
        data["initial_state"] = {"q0": [0.0, 4.0]}

    error = config_error(tmp_path, base_config, edit)
    assert error.path == "initial_state.q0[1]"
    assert "'joint2'" in str(error)


# ---------------------------------------------------------------------------- resolution
def test_ik_branch_selects_the_elbow_sign(
    tmp_path: Path, base_config: dict, true_arm: ArmModel
) -> None:
    """q(0) from IK puts the true tip at X0, with the sign of joint2 the branch asks for."""
    X0 = np.array(base_config["initial_state"]["X0"])
    solutions = {}
    for sign in ("positive", "negative"):
        scenario = load_edited(
            tmp_path,
            base_config,
            _set("initial_state", "ik_branch", value={"joint": "joint2", "sign": sign}),
        )
        q0 = scenario.resolve().q0
        np.testing.assert_allclose(true_arm.position(q0), X0, atol=1e-9)
        solutions[sign] = q0
    assert solutions["positive"][1] > 0.0 > solutions["negative"][1]


def test_scalar_gain_broadcasts_like_a_list(tmp_path: Path, base_config: dict) -> None:
    """A scalar gain gives the same controller gains as the list of that value per joint."""
    scalar = load_edited(tmp_path, base_config, _set("gains", "K_v", value=1000.0)).resolve()
    listed = load_edited(
        tmp_path, base_config, _set("gains", "K_v", value=[1000.0, 1000.0])
    ).resolve()
    np.testing.assert_array_equal(
        scalar.controller_settings.gains.K_v, listed.controller_settings.gains.K_v
    )
    assert np.asarray(scalar.controller_settings.gains.K_v).shape == (2,)


def test_parameter_mapping_equals_list_in_regressor_order(
    tmp_path: Path, base_config: dict
) -> None:
    """θ̂_J and its bounds as {name: value} resolve to the list in the regressor's order."""
    by_name = load_edited(tmp_path, base_config, lambda data: None).resolve()
    names = by_name.regressor.names
    mapping = base_config["estimates"]["theta_J"]

    def as_lists(data: dict[str, Any]) -> None:
        for section, key in (
            ("estimates", "theta_J"),
            ("bounds", "theta_J_min"),
            ("bounds", "theta_J_max"),
        ):
            data[section][key] = [data[section][key][name] for name in names]

    by_order = load_edited(tmp_path, base_config, as_lists).resolve()
    np.testing.assert_array_equal(
        by_name.controller_settings.estimates.theta_J,
        by_order.controller_settings.estimates.theta_J,
    )
    np.testing.assert_array_equal(
        by_name.controller_settings.bounds.theta_J_min,
        by_order.controller_settings.bounds.theta_J_min,
    )
    np.testing.assert_array_equal(
        by_name.controller_settings.estimates.theta_J, np.array([mapping[name] for name in names])
    )


def test_urdf_path_is_relative_to_the_config_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The config's relative URDF path resolves against the file's folder, not the cwd."""
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario(CASE1)
    assert scenario.robot.urdf == PAPER_URDF.resolve()


def test_round_trip_to_yaml_gives_an_equal_scenario(tmp_path: Path) -> None:
    """to_yaml → from_yaml_text / load_scenario gives back an equal scenario."""
    scenario = load_scenario(CASE1)
    assert Scenario.from_yaml_text(scenario.to_yaml()) == scenario
    folder = tmp_path / "elsewhere"
    folder.mkdir()
    path = folder / "copy.yaml"
    path.write_text(scenario.to_yaml(base_dir=folder))
    assert "../" in yaml.safe_load(path.read_text())["robot"]["urdf"]
    assert load_scenario(path) == scenario


def test_edited_scenario_differs_after_round_trip(tmp_path: Path) -> None:
    """Round-trip equality is not vacuous: a changed gain gives an unequal scenario."""
    scenario = load_scenario(CASE1, check=False)
    changed = Scenario.from_yaml_text(scenario.to_yaml().replace("k_p: 200.0", "k_p: 201.0"))
    assert changed != scenario
    assert changed.controller.gains.k_p == 201.0


def test_urdf_without_inertia_on_a_moving_link(tmp_path: Path, base_config: dict) -> None:
    """A moving link without <inertial> is refused before simulating, naming joint and link."""
    import re

    text = PAPER_URDF.read_text()
    link2 = re.search(r'<link name="link2">.*?</link>', text, flags=re.S)
    assert link2 is not None
    stripped = link2.group(0)
    stripped = re.sub(r"<inertial>.*?</inertial>", "", stripped, flags=re.S)
    text = text.replace(link2.group(0), stripped)
    text = re.sub(r'(<link name="object">.*?)<inertial>.*?</inertial>', r"\1", text, flags=re.S)
    urdf = tmp_path / "massless.urdf"
    urdf.write_text(text)
    error = config_error(tmp_path, base_config, _set("robot", "urdf", value=str(urdf)))
    assert error.path == "robot"
    assert "no mass to the links moved by joints ['joint2']" in str(error)
    assert "'link2'" in str(error)


# ---------------------------------------------------------------------------- controller:
def _new_form(data: dict[str, Any]) -> None:
    """Move the SP-ID sections of an old-form config into ``controller: {type: spid}``."""
    data["controller"] = {"type": "spid"}
    for key in ("gains", "estimates", "bounds", "saturation"):
        data["controller"][key] = data.pop(key)


def test_controller_section_is_the_old_top_level_form(tmp_path: Path, base_config: dict) -> None:
    """``controller: {type: spid, ...}`` and the old top-level sections give equal scenarios.

    Without ``type`` the controller is SP-ID; the canonical YAML nests the sections under
    ``controller`` with ``type: spid``.
    """
    old = load_edited(tmp_path, base_config, lambda data: None)
    new = load_edited(tmp_path, base_config, _new_form)
    assert new == old and new.controller.type == "spid"

    def untyped(data: dict[str, Any]) -> None:
        _new_form(data)
        data["controller"].pop("type")

    assert load_edited(tmp_path, base_config, untyped) == old
    written = yaml.safe_load(old.to_yaml())
    assert written["controller"]["type"] == "spid" and "gains" not in written
    assert set(written["controller"]) == {
        "type",
        "gains",
        "estimates",
        "bounds",
        "saturation",
        "adapt",
        "limit_avoidance",
        "torque_adaptation",
    }


@pytest.mark.parametrize(
    ("keys", "value", "path", "message"),
    [
        (("gains", "K_v"), [1000.0, "fast"], "controller.gains.K_v[1]", "expected a number"),
        (("gains", "K_q"), 1.0, "controller.gains.K_q", "valid keys"),
        (("gains", "K_v"), [1000.0] * 3, "controller.gains.K_v", "expected 2 values"),
        (("estimates", "K_N_hat"), [0.0, 1.0], "controller.estimates.K_N_hat[0]", "must be > 0"),
        (
            ("bounds", "theta_J_max", "tip_joint.x"),
            0.6,
            "controller.bounds.theta_J_max['tip_joint.x']",
            "do not contain the initial estimate",
        ),
        (("saturation", "name"), "sigmoid", "controller.saturation.name", "'tanh'"),
        (("adapt",), "sometimes", "controller.adapt", "true or false"),
    ],
)
def test_errors_in_the_controller_section_name_its_paths(
    tmp_path: Path,
    base_config: dict,
    keys: tuple[str, ...],
    value: Any,
    path: str,
    message: str,
) -> None:
    """In the ``controller:`` form every structural and model-level error names its full path."""

    def edit(data: dict[str, Any]) -> None:
        _new_form(data)
        _set("controller", *keys, value=value)(data)

    error = config_error(tmp_path, base_config, edit)
    assert error.path == path
    assert message in str(error)


def test_unknown_controller_type_lists_the_registered_ones(
    tmp_path: Path, base_config: dict
) -> None:
    """A controller type nobody registered fails at controller.type, naming the valid ones."""

    def edit(data: dict[str, Any]) -> None:
        _new_form(data)
        data["controller"]["type"] = "pid"

    error = config_error(tmp_path, base_config, edit)
    assert error.path == "controller.type"
    assert "unknown controller type 'pid'" in str(error) and "'spid'" in str(error)


def test_both_forms_at_once_are_refused(tmp_path: Path, base_config: dict) -> None:
    """Top-level SP-ID sections beside a ``controller:`` section are ambiguous: an error."""

    def edit(data: dict[str, Any]) -> None:
        gains = copy.deepcopy(data["gains"])
        _new_form(data)
        data["gains"] = gains

    error = config_error(tmp_path, base_config, edit)
    assert error.path == "gains"
    assert "not both" in str(error)


def test_damping_rules_are_the_plants(tmp_path: Path, base_config: dict) -> None:
    """Damping errors are the plant's: not positive definite, or of a shape it does not take.

    The message is the plant's reason (its smallest eigenvalue; the shapes it accepts).
    """
    error = config_error(tmp_path, base_config, _set("damping", value=[[1.0, 2.0], [2.0, 1.0]]))
    assert error.path == "damping"
    assert "positive definite; its smallest eigenvalue is -1" in str(error)
    error = config_error(tmp_path, base_config, _set("damping", value=[1.0, 1.0, 1.0]))
    assert error.path == "damping" and "(2,) (diagonal) or (2, 2)" in str(error)
    matrix = load_edited(tmp_path, base_config, _set("damping", value=[[1.0, 0.2], [0.2, 1.0]]))
    np.testing.assert_array_equal(matrix.resolve().plant().damping, [[1.0, 0.2], [0.2, 1.0]])


def test_zero_integral_gain_needs_its_flag(tmp_path: Path, base_config: dict) -> None:
    """K_I = 0 is refused (naming allow_zero_integral) unless the gains set the flag.

    SPIDGains owns the rule; with the flag the controller's K_I is zero.
    """
    error = config_error(tmp_path, base_config, _set("gains", "K_I", value=0.0))
    assert error.path == "gains.K_I" and "allow_zero_integral: true" in str(error)

    def allowed(data: dict[str, Any]) -> None:
        data["gains"]["K_I"] = 0.0
        data["gains"]["allow_zero_integral"] = True

    resolved = load_edited(tmp_path, base_config, allowed).resolve()
    gains = resolved.controller_settings.gains
    assert gains.allow_zero_integral and np.all(gains.K_I == 0.0)
    assert resolved.controller().gains.allow_zero_integral


def test_noise_rule_is_the_simulation_settings(tmp_path: Path, base_config: dict) -> None:
    """The scenario's noise-needs-sampling error is SimulationSettings' own message."""
    from rled_control.errors import InvalidParameterError
    from rled_control.integration.settings import MeasurementNoise, SimulationSettings

    error = config_error(
        tmp_path, base_config, _set("simulation", "noise", value={"position_std": 1e-4})
    )
    with pytest.raises(InvalidParameterError) as domain:
        SimulationSettings(noise=MeasurementNoise(position_std=1e-4))
    assert error.message == domain.value.requirement


def test_resolved_settings_agree_with_the_controller(tmp_path: Path, base_config: dict) -> None:
    """The resolved SP-ID settings are what the built controller uses (registry path)."""
    resolved = load_edited(tmp_path, base_config, lambda data: None).resolve()
    controller = resolved.controller()
    settings = resolved.controller_settings
    assert resolved.controller_type.name == "spid" == controller.name
    assert controller.gains is settings.gains and controller.bounds is settings.bounds
    assert controller.initial_estimates is settings.estimates
    np.testing.assert_array_equal(controller.target, resolved.target)


def test_old_form_and_its_written_controller_form_run_the_same(tmp_path: Path) -> None:
    """The paper config (old form) and its written controller: form run the same, bit for bit.

    Checked over 0.2 s on every recorded series.
    """
    from rled_control.scenario import simulate

    old = load_scenario(CASE1).model_copy(update={"horizon": 0.2})
    path = tmp_path / "written.yaml"
    path.write_text(old.to_yaml(base_dir=tmp_path))
    new = load_scenario(path)
    assert "controller" in yaml.safe_load(path.read_text())
    a, b = simulate(old, progress=False), simulate(new, progress=False)
    for name in ("q", "qd", "I", "u", *a.estimates):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


# ------------------------------------------------------- the extensions: Gamma and a camera
BAD_GAMMA = {
    "negative": (-1.0, "gains.Gamma", ">= 0"),
    "negative entry": ([1.0, -2.0], "gains.Gamma[1]", ">= 0"),
    "one per joint too many": ([1.0, 1.0, 1.0], "gains.Gamma", "expected 2 values.*task axis"),
    "text": ("strong", "gains.Gamma", "number"),
}


@pytest.mark.parametrize("case", list(BAD_GAMMA), ids=list(BAD_GAMMA))
def test_bad_gamma_is_named_by_its_path(tmp_path: Path, base_config: dict, case: str) -> None:
    """A negative, mis-sized or non-numeric Γ fails naming gains.Gamma (and its entry)."""
    value, path, message = BAD_GAMMA[case]
    error = config_error(tmp_path, base_config, _set("gains", "Gamma", value=value))
    assert error.path == path and re.search(message, error.message), (error.path, str(error))


def test_gamma_reaches_the_controller_and_the_written_yaml(
    tmp_path: Path, base_config: dict
) -> None:
    """Γ per task axis resolves to SPIDGains.Gamma and to_yaml writes it back; 0 by default."""
    scenario = load_edited(tmp_path, base_config, _set("gains", "Gamma", value=[3.0, 7.0]))
    np.testing.assert_array_equal(scenario.resolve().controller_settings.gains.Gamma, [3.0, 7.0])
    again = Scenario.from_yaml_text(scenario.to_yaml())
    assert again == scenario and again.controller.gains.Gamma == (3.0, 7.0)
    paper = load_scenario(CASE1)
    assert paper.controller.gains.Gamma == 0.0
    assert not paper.resolve().controller_settings.gains.composite


BAD_CAMERA = {
    "faster than the controller": ({"rate": 2000.0}, "simulation.camera.rate", "exceed.*1000 Hz"),
    "negative latency": ({"rate": 30.0, "latency": -0.01}, "simulation.camera.latency", ">= 0"),
    "reordering jitter": ({"rate": 50.0, "jitter": 0.03}, "simulation.camera.jitter", "period"),
    "no rate": ({"latency": 0.03}, "simulation.camera.rate", "missing"),
    "unknown key": ({"rate": 30.0, "delay": 0.1}, "simulation.camera.delay", "valid keys"),
}


@pytest.mark.parametrize("case", list(BAD_CAMERA), ids=list(BAD_CAMERA))
def test_bad_camera_settings_are_named_by_their_path(
    tmp_path: Path, base_config: dict, case: str
) -> None:
    """A camera faster than the control rate, a negative latency, ...: errors at their key."""
    camera, path, message = BAD_CAMERA[case]

    def edit(data: dict[str, Any]) -> None:
        data["simulation"].update({"mode": "sampled", "camera": camera})

    error = config_error(tmp_path, base_config, edit)
    assert error.path == path and re.search(message, error.message), (error.path, str(error))


def test_a_camera_needs_sampled_mode(tmp_path: Path, base_config: dict) -> None:
    """A camera in a continuous-time run fails at simulation, as noise does."""
    error = config_error(tmp_path, base_config, _set("simulation", "camera", value={"rate": 30}))
    assert error.path == "simulation" and "mode: sampled" in error.message


def test_camera_reaches_the_settings_and_the_record(tmp_path: Path, base_config: dict) -> None:
    """simulation.camera becomes SimulationSettings.camera (the record's) and round-trips."""
    from rled_control.plant.camera import Camera
    from rled_control.results.record import RunRecord

    def edit(data: dict[str, Any]) -> None:
        data["simulation"].update(
            {"mode": "sampled", "camera": {"rate": 30, "latency": 0.033, "jitter": 0.01}}
        )

    scenario = load_edited(tmp_path, base_config, edit)
    camera = scenario.simulation.settings().camera
    assert camera == Camera(rate=30.0, latency=0.033, jitter=0.01, seed=0, predict=True)
    assert Scenario.from_yaml_text(scenario.to_yaml()) == scenario
    resolved = scenario.resolve()
    record = RunRecord.of(
        resolved.plant(),
        resolved.controller(),
        q0=resolved.q0,
        qd0=np.zeros(2),
        I0=np.zeros(2),
        horizon=1.0,
        settings=resolved.simulation,
    )
    assert RunRecord.from_json(record.to_json()).simulation.camera == camera
