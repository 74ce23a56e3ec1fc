"""The controller registry: a registered type is a scenario's controller end to end.

A toy controller type (damping voltage u = −k q̇, no estimates) is registered for the duration
of a test only (the registry is copied and restored by ``monkeypatch``).
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np
import pytest
import yaml

from rled_control.config import registry
from rled_control.config.registry import (
    DEFAULT_CONTROLLER,
    ControllerConfig,
    ControllerInputs,
    ControllerType,
    UnknownControllerError,
    controller_type,
    controller_types,
    register,
)
from rled_control.config.values import PositiveVector
from rled_control.controllers.base import Controller
from rled_control.controllers.spid.config import SPIDConfig
from rled_control.errors import ConfigError
from rled_control.measurement import Measurement
from rled_control.scenario import simulate
from rled_control.scenario.loading import load_scenario
from rled_control.scenario.resolution import ResolutionContext

REPO = Path(__file__).resolve().parent.parent
CASE1 = REPO / "configs" / "paper_case1.yaml"


class ToyConfig(ControllerConfig):
    """``controller: {type: toy, damping_gain: ...}``."""

    type: Literal["toy"] = "toy"
    damping_gain: PositiveVector


@dataclass(frozen=True)
class ToySettings:
    """The toy's resolved gain (n,) and what it was given."""

    damping_gain: np.ndarray


class _Output(NamedTuple):
    voltage: np.ndarray
    state_derivative: np.ndarray
    desired_current: np.ndarray
    error: np.ndarray


class ToyController(Controller):
    """u = −k q̇: no state, no estimates (it brakes the arm where it is)."""

    name = "toy"

    def __init__(self, settings: ToySettings, inputs: ControllerInputs) -> None:
        self.settings_ = settings
        self.inputs = inputs

    @property
    def target(self) -> np.ndarray:  # noqa: D102
        return self.inputs.target

    @property
    def state_size(self) -> int:  # noqa: D102
        return 0

    def initial_state(self) -> np.ndarray:  # noqa: D102
        return np.zeros(0)

    def unpack_state(self, state: np.ndarray) -> Any:  # noqa: D102
        return ()

    def step(self, measurement: Measurement, state: np.ndarray) -> _Output:  # noqa: D102
        voltage = -self.settings_.damping_gain * measurement.qd
        return _Output(voltage, np.zeros(0), np.zeros_like(voltage), measurement.X - self.target)

    def settings(self) -> dict[str, Any]:  # noqa: D102
        return {"damping_gain": self.settings_.damping_gain.tolist()}


def _resolve_toy(section: ToyConfig, context: ResolutionContext) -> ToySettings:
    return ToySettings(context.joint_vector("damping_gain", section.damping_gain))


class OracleConfig(ToyConfig):
    """``controller: {type: oracle, damping_gain: ...}``: the toy, declared an oracle."""

    type: Literal["oracle"] = "oracle"  # type: ignore[assignment]


def _toy_type(name: str = "toy", *, oracle: bool = False) -> ControllerType[Any, Any]:
    return ControllerType(
        name=name,
        summary="a damping voltage, for the registry's tests",
        section=OracleConfig if oracle else ToyConfig,
        resolve=_resolve_toy,
        build=ToyController,
        reads_true_model=oracle,
    )


@pytest.fixture()
def isolated_registry(monkeypatch: pytest.MonkeyPatch) -> None:
    """The registry as it is, restored after the test."""
    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))


def _toy_config(tmp_path: Path, controller: dict[str, Any]) -> Path:
    data = yaml.safe_load(CASE1.read_text())
    data["robot"]["urdf"] = str(REPO / "robots" / "urdf" / "liu_poignet_2link.urdf")
    for key in ("gains", "estimates", "bounds", "saturation"):
        data.pop(key)
    data["controller"] = copy.deepcopy(controller)
    data["horizon"] = 0.05
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_spid_is_registered_and_the_default() -> None:
    """The built-in SP-ID type is registered with its section, and is the default type."""
    spid = controller_type("spid")
    assert spid.section is SPIDConfig and not spid.reads_true_model
    assert DEFAULT_CONTROLLER == "spid" and spid in controller_types()


def test_unknown_name_lists_the_registered_types() -> None:
    """Looking up an unregistered name is a KeyError naming the registered ones."""
    with pytest.raises(UnknownControllerError, match="registered types: .*'spid'") as info:
        controller_type("nope")
    assert isinstance(info.value, KeyError) and "spid" in info.value.available


@pytest.mark.usefixtures("isolated_registry")
def test_a_registered_type_runs_from_a_config(tmp_path: Path) -> None:
    """``controller: {type: toy, ...}`` loads, resolves, builds and simulates via the registry.

    Its section is validated by its own class (paths and valid keys are the toy's), the
    resolved controller is the toy, and the run's record names it and has no estimates.
    """
    register(_toy_type())
    path = _toy_config(tmp_path, {"type": "toy", "damping_gain": [2.0, 3.0]})
    scenario = load_scenario(path)
    resolved = scenario.resolve()
    controller = resolved.controller()
    assert isinstance(controller, ToyController)
    np.testing.assert_array_equal(controller.settings_.damping_gain, [2.0, 3.0])
    assert controller.inputs.plant is None  # not an oracle: no true model
    result = simulate(resolved, progress=False)
    assert result.record.controller.type == "toy" and result.estimates == {}
    assert result.record.controller.settings == {"damping_gain": [2.0, 3.0]}
    again = type(scenario).from_yaml_text(scenario.to_yaml())
    assert again == scenario and again.controller.type == "toy"

    bad = _toy_config(tmp_path, {"type": "toy", "damping_gain": [2.0, -1.0]})
    with pytest.raises(ConfigError) as error:
        load_scenario(bad)
    assert error.value.path == "controller.damping_gain[1]"
    wrong_length = _toy_config(tmp_path, {"type": "toy", "damping_gain": [2.0, 1.0, 1.0]})
    with pytest.raises(ConfigError, match="expected 2 values") as error:
        load_scenario(wrong_length)
    assert error.value.path == "controller.damping_gain"
    unknown = _toy_config(tmp_path, {"type": "toy", "damping_gain": 1.0, "gains": {}})
    with pytest.raises(ConfigError, match="valid keys: \\['damping_gain', 'type'\\]") as error:
        load_scenario(unknown)
    assert error.value.path == "controller.gains"


@pytest.mark.usefixtures("isolated_registry")
def test_only_an_oracle_type_is_given_the_true_plant(tmp_path: Path) -> None:
    """A type declaring ``reads_true_model`` gets the true plant; any other type gets None."""
    register(_toy_type())
    register(_toy_type("oracle", oracle=True))
    honest = load_scenario(_toy_config(tmp_path, {"type": "toy", "damping_gain": 1.0}))
    oracle = load_scenario(_toy_config(tmp_path, {"type": "oracle", "damping_gain": 1.0}))
    assert honest.resolve().controller().inputs.plant is None
    plant = oracle.resolve().controller().inputs.plant
    assert plant is not None
    np.testing.assert_array_equal(plant.actuators.resistance, [15.0, 15.0])


@pytest.mark.usefixtures("isolated_registry")
def test_register_refuses_a_taken_name_and_a_mismatched_section() -> None:
    """A second entry under a taken name, or a section whose type is not the name, is refused."""
    entry = register(_toy_type())
    assert register(entry) is entry  # the same entry again is harmless
    with pytest.raises(ValueError, match="registered already"):
        register(_toy_type().__class__(**{**vars(_toy_type()), "summary": "another"}))
    with pytest.raises(ValueError, match="Literal\\['other'\\]"):
        register(ControllerType("other", "x", ToyConfig, _resolve_toy, ToyController))


@pytest.mark.usefixtures("isolated_registry")
def test_a_plug_in_registers_like_a_built_in_and_joins_compare_by_declaration() -> None:
    """A plug-in registers after the built-ins and ``compared`` puts it in compare's default.

    compare's default set is read from the registry, so no list is edited.
    """
    from rled_control.config.registry import compared_controllers, register_controller
    from rled_control.controllers import BUILT_IN

    built_in = [entry.name for entry in BUILT_IN]
    assert [entry.name for entry in controller_types()] == built_in
    assert "toy" not in compared_controllers()
    toy = dataclasses.replace(_toy_type(), compared=True)
    assert register_controller(toy) is toy
    assert [entry.name for entry in controller_types()] == [*built_in, "toy"]
    assert compared_controllers()[-1] == "toy"
    assert compared_controllers()[:-1] == tuple(e.name for e in BUILT_IN if e.compared)


def test_the_old_scenario_module_paths_warn_and_give_the_moved_modules() -> None:
    """The old ``rled_control.scenario.*`` controller paths give the moved modules, and warn.

    The DeprecationWarning names where each module lives now.
    """
    import importlib
    import sys

    from rled_control._moved import MOVED_MODULES
    from rled_control.controllers.spid import config

    old = [name for name in MOVED_MODULES if name.startswith("rled_control.scenario.")]
    assert len(old) == 7
    for name in old:
        sys.modules.pop(name, None)
        with pytest.warns(DeprecationWarning, match=f"{name} moved to {MOVED_MODULES[name]}"):
            module = importlib.import_module(name)
        assert module is importlib.import_module(MOVED_MODULES[name])
    assert importlib.import_module("rled_control.scenario.spid") is config
