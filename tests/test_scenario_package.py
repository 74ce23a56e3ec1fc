"""The scenario package's modules import one way, and nothing in it imports the builder.

Read from the source (AST): every module-level import of ``rled_control.scenario.X`` inside
the package names a module listed before the importing one in :data:`ORDER`; imports inside
functions (the entry points of :class:`~rled_control.scenario.Scenario`) and under
``TYPE_CHECKING`` are not module-level and are not counted.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "rled_control" / "scenario"
#: The stages, in the order they may import each other.
ORDER = (
    "values",
    "registry",
    "true_system",
    "initial_state",
    "simulation_config",
    "schema",
    "loading",
    "resolution",
    "spid",
    "current_loop",
    "adaptive_jacobian_cascade",
    "approximate_jacobian",
    "ta_pd",
    "derivation",
    "running",
)


def _module_imports(path: Path) -> set[str]:
    """The ``rled_control...`` modules ``path`` imports at module level."""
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
