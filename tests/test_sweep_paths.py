"""Scenario paths: parsing, setting a field on a scenario's data, and what validation says."""

from __future__ import annotations

from pathlib import Path

import pytest

from rled_control.errors import ConfigError
from rled_control.scenario import Scenario, load_scenario
from rled_control.sweep.paths import ScenarioPath, ScenarioPathError, set_path

CASE1 = Path(__file__).resolve().parent.parent / "configs" / "paper_case1.yaml"


@pytest.fixture(scope="module")
def case1_data() -> dict:
    """The data of configs/paper_case1.yaml, as a sweep sees a base."""
    return load_scenario(CASE1, check=False).model_dump(mode="json")


@pytest.mark.parametrize(
    ("text", "parts"),
    [
        ("horizon", ("horizon",)),
        ("gains.k_p", ("gains", "k_p")),
        ("gains.K_v[1]", ("gains", "K_v", 1)),
        ("estimates.theta_J['joint2.x']", ("estimates", "theta_J", "joint2.x")),
        ('bounds.theta_J_min["tip_joint.y"]', ("bounds", "theta_J_min", "tip_joint.y")),
        ("damping[0][1]", ("damping", 0, 1)),
    ],
)
def test_parse_splits_sections_keys_and_indices(text: str, parts: tuple) -> None:
    """A path splits into its keys and list indices, as the scenario's errors write them."""
    assert ScenarioPath.parse(text).parts == parts


@pytest.mark.parametrize("text", ["", "  ", "gains..k_p", "[1]", "gains k_p", "gains[1]x", "1a"])
def test_parse_refuses_malformed_paths(text: str) -> None:
    """Malformed paths raise ScenarioPathError (a ValueError) naming the path."""
    with pytest.raises(ScenarioPathError) as caught:
        ScenarioPath.parse(text)
    assert isinstance(caught.value, ValueError)


def test_set_path_changes_one_field_of_a_copy(case1_data: dict) -> None:
    """set_path returns changed data and leaves its input as it was."""
    changed = set_path(case1_data, ScenarioPath.parse("gains.k_p"), 150.0)
    assert changed["gains"]["k_p"] == 150.0
    assert case1_data["gains"]["k_p"] == 200.0
    changed.pop("gains")
    reference = dict(case1_data)
    reference.pop("gains")
    assert changed == reference


def test_set_path_indexes_lists_and_quoted_keys(case1_data: dict) -> None:
    """A list element and a parameter whose name holds a dot are set in place."""
    changed = set_path(case1_data, ScenarioPath.parse("estimates.L_hat[1]"), 2.0)
    changed = set_path(changed, ScenarioPath.parse("estimates.theta_J['joint2.x']"), 0.45)
    assert changed["estimates"]["L_hat"] == [2.5, 2.0]
    assert changed["estimates"]["theta_J"]["joint2.x"] == 0.45
    assert Scenario.from_dict(changed).estimates.L_hat == (2.5, 2.0)


def test_set_path_creates_an_absent_section(case1_data: dict) -> None:
    """A None section (no noise) is created, so validation fills its other fields."""
    changed = set_path(case1_data, ScenarioPath.parse("simulation.noise.position_std"), 1e-4)
    changed = set_path(changed, ScenarioPath.parse("simulation.mode"), "sampled")
    noise = Scenario.from_dict(changed).simulation.noise
    assert noise is not None and noise.position_std == 1e-4 and noise.seed == 0


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("gains.k_p.x", "gains.k_p is float"),
        ("estimates.L_hat[2]", "index 2 is outside estimates.L_hat"),
        ("gains[0]", "gains is a section"),
        ("estimates.L_hat.first", "index it as estimates.L_hat[0]"),
    ],
)
def test_set_path_explains_a_path_it_cannot_follow(case1_data: dict, text: str, words: str) -> None:
    """A path through a number, past a list's end or indexing a section names where it fails."""
    with pytest.raises(ScenarioPathError) as caught:
        set_path(case1_data, ScenarioPath.parse(text), 1.0)
    assert words in str(caught.value)
    assert caught.value.path == text


def test_a_misspelt_key_is_named_by_validation(case1_data: dict) -> None:
    """Setting an unknown key passes set_path; validation names its path and the valid keys."""
    changed = set_path(case1_data, ScenarioPath.parse("gains.kp"), 150.0)
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(changed)
    assert caught.value.path == "gains.kp"
    assert "valid keys" in str(caught.value) and "'k_p'" in str(caught.value)


def test_overlaps_is_prefix_containment() -> None:
    """Two paths overlap when one lies inside the other."""
    gains = ScenarioPath.parse("gains")
    assert gains.overlaps(ScenarioPath.parse("gains.k_p"))
    assert ScenarioPath.parse("gains.K_v[1]").overlaps(ScenarioPath.parse("gains.K_v"))
    assert not ScenarioPath.parse("gains.K_v").overlaps(ScenarioPath.parse("gains.K_I"))
    assert not ScenarioPath.parse("gains.K_v[0]").overlaps(ScenarioPath.parse("gains.K_v[1]"))
