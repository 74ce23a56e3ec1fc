"""Plug-ins: controllers from a researcher's own file or an installed package.

A plug-in is Python code that calls :func:`rled_control.register_controller` when it is
imported. Two ways in, and no edit to the package for either:

* **a file or a module named on the command line**, ``--plugin PATH_OR_MODULE`` (repeatable)
  on ``rled-control run``, ``compare``, ``check`` and ``sweep``, or :func:`load_plugin` from
  Python. A path (it ends in ``.py`` or names an existing file) is imported under a module
  name derived from its absolute path, once per process; anything else is a module name
  imported with :func:`importlib.import_module`. ``rled-control sweep`` records the plug-ins
  in its spec (``plugins:``) and every Dask worker imports them before it runs a row
  (:mod:`rled_control.sweep.engine`).
* **an installed package** declares an entry point in the group :data:`ENTRY_POINT_GROUP`::

      [project.entry-points."rled_control.controllers"]
      my_law = "my_package.my_law"             # a module whose import registers it
      other = "my_package.laws:OTHER_TYPE"     # or a ControllerType, registered here

  The registry loads every such entry point with the built-in controllers, at its first
  look-up (:func:`rled_control.config.registry.controller_types`), in every process.

A plug-in that fails to import is a :class:`PluginError` naming it (the path, the module or
the entry point) and what went wrong; on the command line that is exit status 2.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import importlib.util
import sys
from collections.abc import Iterable
from pathlib import Path
from types import ModuleType

from rled_control.errors import RLEDControlError

__all__ = [
    "ENTRY_POINT_GROUP",
    "PluginError",
    "entry_point_values",
    "is_plugin_path",
    "load_plugin",
    "load_plugins",
    "plugin_source",
]

#: The entry-point group of installed controller plug-ins.
ENTRY_POINT_GROUP = "rled_control.controllers"
#: Prefix of the module name a plug-in file is imported under.
_FILE_MODULE_PREFIX = "rled_control_plugin_"


class PluginError(RLEDControlError, ImportError):
    """A plug-in could not be imported (or an entry point could not be loaded).

    Attributes:
        plugin: what was named: a file path, a module name, or ``name = value`` of an
            entry point.
        reason: what went wrong.
    """

    def __init__(self, plugin: str, reason: str) -> None:
        self.plugin = plugin
        self.reason = reason
        super().__init__(f"plug-in {plugin}: {reason}")


def is_plugin_path(source: str) -> bool:
    """Whether ``source`` names a file (ends in ``.py``, holds a path separator, or exists)."""
    return source.endswith(".py") or "/" in source or "\\" in source or Path(source).is_file()


def plugin_source(source: str, base_dir: Path | None = None) -> str:
    """``source`` as a worker elsewhere can import it: a file as its absolute path.

    Args:
        source: a path or a module name.
        base_dir: the folder a relative path is relative to (default: the current one).
    """
    if not is_plugin_path(source):
        return source
    path = Path(source).expanduser()
    if not path.is_absolute():
        path = (base_dir or Path.cwd()) / path
    return str(path.resolve())


def _module_name(path: Path) -> str:
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    stem = "".join(c if c.isalnum() else "_" for c in path.stem)
    return f"{_FILE_MODULE_PREFIX}{stem}_{digest}"


def _import_file(path: Path, shown: str) -> ModuleType:
    name = _module_name(path)
    loaded = sys.modules.get(name)
    if loaded is not None:
        return loaded
    if not path.is_file():
        raise PluginError(shown, f"no such file '{path}'")
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise PluginError(shown, f"'{path}' cannot be imported as Python")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # before executing: dataclasses and pickling look it up
    try:
        spec.loader.exec_module(module)
    except BaseException as error:
        sys.modules.pop(name, None)
        if isinstance(error, PluginError):
            raise
        if not isinstance(error, Exception):
            raise
        raise PluginError(shown, f"importing it raised {type(error).__name__}: {error}") from error
    return module


def load_plugin(source: str) -> ModuleType:
    """Import the plug-in ``source`` (a ``.py`` file or a module name) once; return it.

    Importing the same file again returns the module imported first (its controllers stay
    registered once).

    Raises:
        PluginError: the file does not exist, the module cannot be found, or importing it
            raised (the error names the plug-in and the exception).
    """
    if is_plugin_path(source):
        return _import_file(Path(plugin_source(source)), repr(source))
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as error:
        if error.name is not None and source.startswith(error.name):
            raise PluginError(
                repr(source),
                "no module of that name (give a path to a .py file, or a module on sys.path)",
            ) from None
        raise PluginError(
            repr(source), f"importing it raised ModuleNotFoundError: {error}"
        ) from error
    except Exception as error:
        raise PluginError(
            repr(source), f"importing it raised {type(error).__name__}: {error}"
        ) from error


def load_plugins(sources: Iterable[str]) -> tuple[str, ...]:
    """Import every plug-in of ``sources`` in order (:func:`load_plugin`); return them.

    Raises:
        PluginError: as :func:`load_plugin`, for the first that fails.
    """
    sources = tuple(sources)
    for source in sources:
        load_plugin(source)
    return sources


def entry_point_values() -> tuple[tuple[str, object], ...]:
    """Load every entry point of :data:`ENTRY_POINT_GROUP`: ``(name = value, loaded object)``.

    Raises:
        PluginError: an entry point failed to load (named as ``name = value`` with its
            distribution).
    """
    loaded = []
    for point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = getattr(point, "dist", None)
        where = f" (distribution {dist.name})" if dist is not None else ""
        shown = f"entry point {point.name} = {point.value!r} of group {ENTRY_POINT_GROUP}{where}"
        try:
            loaded.append((shown, point.load()))
        except Exception as error:
            raise PluginError(
                shown, f"loading it raised {type(error).__name__}: {error}"
            ) from error
    return tuple(loaded)
