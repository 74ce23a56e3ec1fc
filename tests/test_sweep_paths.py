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
        ("controller.gains.k_p", ("controller", "gains", "k_p")),
        ("controller.gains.K_v[1]", ("controller", "gains", "K_v", 1)),
        ("controller.type", ("controller", "type")),
        (
            "controller.estimates.theta_J['joint2.x']",
            ("controller", "estimates", "theta_J", "joint2.x"),
        ),
        (
            'controller.bounds.theta_J_min["tip_joint.y"]',
            ("controller", "bounds", "theta_J_min", "tip_joint.y"),
        ),
        ("damping[0][1]", ("damping", 0, 1)),
    ],
)
def test_parse_splits_sections_keys_and_indices(text: str, parts: tuple) -> None:
    """A path splits into its keys and list indices, as the scenario's errors write them."""
    path = ScenarioPath.parse(text)
    assert path.parts == parts
    assert path.text == text and path.name == text.replace('"', "'")


@pytest.mark.parametrize("section", ["gains", "estimates", "bounds", "saturation"])
def test_old_form_sections_are_read_under_controller(section: str) -> None:
    """``gains.k_p`` is ``controller.gains.k_p``, as a scenario file's top-level form is read.

    The sections mapped are the loader's own (OLD_FORM_SECTIONS); the text stays as written.
    """
    from rled_control.scenario.loading import OLD_FORM_SECTIONS

    assert section in OLD_FORM_SECTIONS
    old = ScenarioPath.parse(f"{section}.x[0]")
    new = ScenarioPath.parse(f"controller.{section}.x[0]")
    assert old.parts == new.parts and old.name == new.name == f"controller.{section}.x[0]"
    assert old.text == f"{section}.x[0]" and old.overlaps(new)


@pytest.mark.parametrize("key", ["adapt", "limit_avoidance.width", "type"])
def test_a_controller_key_at_the_top_level_names_the_path_to_write(key: str) -> None:
    """Controller keys that never stood at the top level are refused with their new path."""
    with pytest.raises(ScenarioPathError, match=rf"write 'controller\.{key}'"):
        ScenarioPath.parse(key)


@pytest.mark.parametrize("text", ["", "  ", "gains..k_p", "[1]", "gains k_p", "gains[1]x", "1a"])
def test_parse_refuses_malformed_paths(text: str) -> None:
    """Malformed paths raise ScenarioPathError (a ValueError) naming the path."""
    with pytest.raises(ScenarioPathError) as caught:
        ScenarioPath.parse(text)
    assert isinstance(caught.value, ValueError)


def test_set_path_changes_one_field_of_a_copy(case1_data: dict) -> None:
    """set_path returns changed data and leaves its input as it was."""
    changed = set_path(case1_data, ScenarioPath.parse("controller.gains.k_p"), 150.0)
    assert changed["controller"]["gains"]["k_p"] == 150.0
    assert case1_data["controller"]["gains"]["k_p"] == 200.0
    assert set_path(case1_data, ScenarioPath.parse("gains.k_p"), 150.0) == changed  # old form
    changed["controller"]["gains"]["k_p"] = 200.0
    assert changed == case1_data


def test_set_path_indexes_lists_and_quoted_keys(case1_data: dict) -> None:
    """A list element and a parameter whose name holds a dot are set in place."""
    changed = set_path(case1_data, ScenarioPath.parse("controller.estimates.L_hat[1]"), 2.0)
    changed = set_path(changed, ScenarioPath.parse("estimates.theta_J['joint2.x']"), 0.45)
    estimates = changed["controller"]["estimates"]
    assert estimates["L_hat"] == [2.5, 2.0]
    assert estimates["theta_J"]["joint2.x"] == 0.45
    assert Scenario.from_dict(changed).controller.estimates.L_hat == (2.5, 2.0)


def test_set_path_creates_an_absent_section(case1_data: dict) -> None:
    """A None section (no noise) is created, so validation fills its other fields."""
    changed = set_path(case1_data, ScenarioPath.parse("simulation.noise.position_std"), 1e-4)
    changed = set_path(changed, ScenarioPath.parse("simulation.mode"), "sampled")
    noise = Scenario.from_dict(changed).simulation.noise
    assert noise is not None and noise.position_std == 1e-4 and noise.seed == 0


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("controller.gains.k_p.x", "controller.gains.k_p is float"),
        ("controller.estimates.L_hat[2]", "index 2 is outside controller.estimates.L_hat"),
        ("gains[0]", "controller.gains is a section"),
        ("estimates.L_hat.first", "index it as controller.estimates.L_hat[0]"),
        ("robot[0]", "robot is a section"),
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
    changed = set_path(case1_data, ScenarioPath.parse("controller.gains.kp"), 150.0)
    with pytest.raises(ConfigError) as caught:
        Scenario.from_dict(changed)
    assert caught.value.path == "controller.gains.kp"
    assert "valid keys" in str(caught.value) and "'k_p'" in str(caught.value)


def test_overlaps_is_prefix_containment() -> None:
    """Two paths overlap when one lies inside the other."""
    gains = ScenarioPath.parse("gains")
    assert gains.overlaps(ScenarioPath.parse("gains.k_p"))
    assert ScenarioPath.parse("gains.K_v[1]").overlaps(ScenarioPath.parse("gains.K_v"))
    assert not ScenarioPath.parse("gains.K_v").overlaps(ScenarioPath.parse("gains.K_I"))
    assert not ScenarioPath.parse("gains.K_v[0]").overlaps(ScenarioPath.parse("gains.K_v[1]"))
