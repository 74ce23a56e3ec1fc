"""The scenario and controller packages import one way, and nothing there imports the builder.

Read from the source (AST). Inside :mod:`rled_control.scenario`, every module-level import of
``rled_control.scenario.X`` names a module listed before the importing one in :data:`ORDER`.
Every registered controller's package (found through the registry, not listed here) keeps its
law free of YAML (no pydantic, no :mod:`rled_control.config`, no :mod:`rled_control.scenario`)
and its config free of the scenario package; :mod:`rled_control.config` imports neither the
controllers nor the scenario. Imports inside functions (the entry points of
:class:`~rled_control.scenario.Scenario`) and under ``TYPE_CHECKING`` are not module-level and
are not counted.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

from rled_control.scenario import controller_types

ROOT = Path(__file__).resolve().parent.parent / "rled_control"
PACKAGE = ROOT / "scenario"
#: The stages, in the order they may import each other.
ORDER = (
    "plant_section",
    "true_system",
    "initial_state",
    "simulation_config",
    "schema",
    "loading",
    "paths",
    "engine",
    "resolution",
    "derivation",
    "running",
)
#: What a law (``law.py``) must not import: anything that knows YAML.
YAML_LAYERS = ("pydantic", "yaml", "rled_control.config", "rled_control.scenario")


def _module_imports(path: Path) -> set[str]:
    """The modules ``path`` imports at module level."""
    tree = ast.parse(path.read_text())
    found: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.If):  # ``if TYPE_CHECKING:`` blocks hold type-only imports
            continue
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            if node.module == "rled_control.scenario":
                found.update(f"rled_control.scenario.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def _under(name: str, layers: tuple[str, ...]) -> bool:
    return any(name == layer or name.startswith(layer + ".") for layer in layers)


def _controller_folders() -> list[Path]:
    """The package folder of every registered controller type (from its section's module)."""
    folders = {
        Path(sys.modules[entry.section.__module__].__file__ or "").parent
        for entry in controller_types()
    }
    return sorted(folders)


def test_every_module_is_in_the_order() -> None:
    """The order lists exactly the package's modules (a new module must take its place)."""
    modules = {path.stem for path in PACKAGE.glob("*.py") if path.stem != "__init__"}
    assert modules == set(ORDER)


@pytest.mark.parametrize("module", ORDER)
def test_a_stage_imports_only_earlier_stages(module: str) -> None:
    """Module ``module`` imports, at module level, only stages before it, and not the builder."""
    imports = _module_imports(PACKAGE / f"{module}.py")
    stages = {
        name.rsplit(".", 1)[-1] for name in imports if name.startswith("rled_control.scenario.")
    }
    later = set(ORDER[ORDER.index(module) :])
    assert not stages & later, f"{module} imports {sorted(stages & later)}"
    assert "rled_control.design.from_arm" not in imports


def test_every_registered_controller_lives_in_its_own_package() -> None:
    """Each registered type's section is in ``controllers/NAME/config.py`` beside its law."""
    folders = _controller_folders()
    assert len(folders) == len(controller_types())
    for folder in folders:
        assert folder.parent == ROOT / "controllers", folder
        assert (folder / "law.py").is_file() and (folder / "config.py").is_file(), folder


def test_laws_know_no_yaml_and_configs_know_no_scenario() -> None:
    """No law imports pydantic, config or scenario; no controller config imports scenario."""
    for folder in _controller_folders():
        law = _module_imports(folder / "law.py")
        assert not [name for name in law if _under(name, YAML_LAYERS)], folder
        config = _module_imports(folder / "config.py")
        assert not [name for name in config if _under(name, ("rled_control.scenario",))], folder


def test_the_config_layer_imports_neither_controllers_nor_scenario() -> None:
    """``rled_control.config`` sits below both (the built-ins are imported by name only)."""
    paths = sorted((ROOT / "config").glob("*.py"))
    assert {path.stem for path in paths} >= {"values", "registry"}
    for path in paths:
        imports = _module_imports(path)
        above = ("rled_control.controllers", "rled_control.scenario")
        assert not [name for name in imports if _under(name, above)], path


def test_the_design_rules_are_imported_only_by_the_deprecated_from_arm() -> None:
    """No module of the package imports ``rled_control.design``, at any level, but one.

    The exception is the function-level import inside the deprecated ``Scenario.from_arm``
    (``scenario/schema.py``), which warns and calls ``rled_control.scenario_from_arm``: the
    design rules import the scenario package, never the reverse.
    """
    found = []
    for path in sorted(PACKAGE.glob("*.py")):
        tree = ast.parse(path.read_text())
        functions = [node for node in ast.walk(tree) if isinstance(node, ast.FunctionDef)]
        for node in ast.walk(tree):
            names = (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [alias.name for alias in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            if any(name.startswith("rled_control.design") for name in names):
                inside = [f.name for f in functions if node in ast.walk(f)]
                found.append((path.stem, inside))
    assert found == [("schema", ["from_arm"])]
