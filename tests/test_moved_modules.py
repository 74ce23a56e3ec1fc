"""The module paths of the flat layout (0.1) keep working, warning where each one moved."""

from __future__ import annotations

import importlib
import importlib.util
import os
import subprocess
import sys
import warnings

import pytest

import rled_control
from rled_control._moved import MOVED_MODULES


@pytest.mark.parametrize(("old", "new"), sorted(MOVED_MODULES.items()))
def test_an_old_path_is_the_new_module_and_warns_where_it_moved(old: str, new: str) -> None:
    """``import OLD`` gives the very module NEW, with a DeprecationWarning that names NEW."""
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    assert module is importlib.import_module(new)
    messages = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]
    assert any(new in message and old in message for message in messages), messages


def test_every_new_home_exists_and_no_old_path_shadows_a_module() -> None:
    """Each alias points at a real module, and no alias hides a module that still exists."""
    for old, new in MOVED_MODULES.items():
        assert importlib.util.find_spec(new) is not None, new
        path = old.split(".")
        parent = importlib.import_module(".".join(path[:-1]))
        candidates = [f"{folder}/{path[-1]}.py" for folder in getattr(parent, "__path__", [])] + [
            f"{folder}/{path[-1]}/__init__.py" for folder in getattr(parent, "__path__", [])
        ]
        assert not any(os.path.exists(candidate) for candidate in candidates), old


def test_the_public_names_of_the_package_import_without_a_warning() -> None:
    """``import rled_control`` and its ``__all__`` use only the new paths (no warning)."""
    code = (
        "import warnings; warnings.simplefilter('error', DeprecationWarning)\n"
        "import rled_control\n"
        "[getattr(rled_control, name) for name in rled_control.__all__]\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert rled_control.summarize is not None
