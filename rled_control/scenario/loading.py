"""Loading: strict YAML text or plain data into a validated :class:`Scenario`.

* :func:`parse_yaml` reads YAML with a loader that rejects duplicate keys (PyYAML keeps the
  last one silently) and reports malformed YAML with its line and column.
* :func:`scenario_from_data` validates plain data against the schema and turns pydantic's
  errors into one :class:`~rled_control.errors.ConfigError` whose ``path`` names the offending
  key (``gains.K_v[1]``) and whose message says what is valid (the section's keys for an
  unknown key, the accepted forms for a wrong type).
* :func:`load_scenario` reads a file (relative paths inside it are relative to its folder)
  and, by default, also runs the model-level checks of :meth:`Scenario.resolve`.

This is the YAML boundary, and the one place that knows the form scenarios had before they
named their controller: ``gains``, ``estimates``, ``bounds`` and ``saturation`` at the top
level (:data:`OLD_FORM_SECTIONS`) are read as ``controller: {type: spid, ...}``, and an error
in such a file names the key as the file spells it (``gains.K_v[1]``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rled_control.config.registry import DEFAULT_CONTROLLER
from rled_control.config.values import key_path, show
from rled_control.errors import ConfigError
from rled_control.scenario.schema import Scenario, section_at
from rled_control.support.safe_yaml import BoundedLoader, YAMLAliasError

__all__ = [
    "OLD_FORM_SECTIONS",
    "load_scenario",
    "parse_yaml",
    "scenario_from_data",
    "scenario_from_yaml_text",
]


class _StrictLoader(BoundedLoader):
    """A YAML loader that rejects duplicate keys (PyYAML keeps the last one silently).

    A :class:`~rled_control.support.safe_yaml.BoundedLoader`: aliases that expand the document
    beyond its bound are refused too.
    """


class _DuplicateKeyError(yaml.YAMLError):
    def __init__(self, line: int, message: str) -> None:
        super().__init__(message)
        self.line = line
        self.message = message


def _construct_mapping(loader: _StrictLoader, node: yaml.MappingNode, deep: bool = False) -> Any:
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        line = key_node.start_mark.line + 1
        if key in seen:
            raise _DuplicateKeyError(
                line, f"duplicate key {key!r} (first given on line {seen[key]})"
            )
        seen[key] = line
    return loader.construct_mapping(node, deep=deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def parse_yaml(text: str, source: str | None = None) -> Any:
    """Parse YAML text strictly; raise ConfigError naming the line.

    Duplicate keys are errors, and so are aliases that expand the document beyond
    :data:`~rled_control.support.safe_yaml.MAX_EXPANDED_NODES` nodes (a "billion laughs" file).
    """
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except _DuplicateKeyError as error:
        raise ConfigError(f"line {error.line}", error.message, source) from None
    except YAMLAliasError as error:
        raise ConfigError("(yaml)", error.problem, source) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "(yaml)"
        problem = getattr(error, "problem", None) or str(error)
        raise ConfigError(where, f"malformed YAML: {problem}", source) from None


def scenario_from_yaml_text(
    text: str,
    *,
    base_dir: str | os.PathLike[str] | None = None,
    source: str | None = None,
) -> Scenario:
    """Parse and validate a scenario from YAML text (see :meth:`Scenario.from_yaml_text`)."""
    return scenario_from_data(parse_yaml(text, source), base_dir=base_dir, source=source)


def scenario_from_data(
    data: Any,
    *,
    base_dir: str | os.PathLike[str] | None = None,
    source: str | None = None,
) -> Scenario:
    """Validate a scenario from plain data (see :meth:`Scenario.from_dict`).

    The SP-ID sections may stand at the top level (:data:`OLD_FORM_SECTIONS`); errors then
    name the keys as the data gives them.
    """
    return _validate(data, base_dir, source)[0]


def load_scenario(path: str | os.PathLike[str], *, check: bool = True) -> Scenario:
    """Read a scenario YAML file and validate it.

    Args:
        path: the YAML file. Relative paths inside it are relative to its folder.
        check: also run the model-level checks of :meth:`Scenario.resolve` (vector
            lengths, names, bounds, reachability); they load the URDF and the regressor.

    Raises:
        ConfigError: the file is missing, a folder or not UTF-8 text, or the scenario is
            invalid (``error.path`` names the key as the file spells it).
    """
    file = Path(path).expanduser()
    source = str(path)
    if file.is_dir():
        raise ConfigError("(file)", f"'{file}' is a folder, not a scenario file", source)
    if not file.is_file():
        raise ConfigError("(file)", f"scenario file not found: '{file}'", source)
    try:
        text = file.read_bytes().decode("utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(
            "(file)",
            f"not UTF-8 text (byte offset {error.start}); a scenario is a YAML file",
            source,
        ) from None
    data = parse_yaml(text, source)
    scenario, old_form = _validate(data, file.resolve().parent, source)
    if check:
        try:
            scenario.resolve(source=source)
        except ConfigError as error:
            raise _as_written(error, old_form) from None
    return scenario


#: The SP-ID sections a scenario may give at its top level, the form before ``controller:``
#: named the controller; read as ``controller: {type: spid, <these sections>}``.
OLD_FORM_SECTIONS = ("gains", "estimates", "bounds", "saturation")


def _validate(
    data: Any, base_dir: str | os.PathLike[str] | None, source: str | None
) -> tuple[Scenario, bool]:
    """The validated scenario, and whether ``data`` used the old top-level SP-ID form."""
    if not isinstance(data, dict):
        raise ConfigError(
            "(top level)", f"expected a mapping of sections, got {show(data)}", source
        )
    old = [key for key in OLD_FORM_SECTIONS if key in data]
    if old and "controller" in data:
        raise ConfigError(
            old[0],
            f"give the SP-ID sections {old} inside controller: or at the top level (the "
            "form without controller:), not both",
            source,
        )
    if old:
        sections = {key: data[key] for key in old}
        data = {key: value for key, value in data.items() if key not in old}
        data["controller"] = {"type": DEFAULT_CONTROLLER, **sections}
    context = {"base_dir": Path(base_dir).resolve() if base_dir is not None else Path.cwd()}
    try:
        return Scenario.model_validate(data, context=context), bool(old)
    except ValidationError as error:
        raise _as_written(_config_error(error, data, source), bool(old)) from None


def _as_written(error: ConfigError, old_form: bool) -> ConfigError:
    """``error`` with its path as the file spells it: ``gains.K_v`` in the old form."""
    if not old_form:
        return error
    head, _, rest = error.path.partition(".")
    section = rest.partition(".")[0].partition("[")[0]
    if head != "controller" or section not in OLD_FORM_SECTIONS:
        return error
    return ConfigError(rest, error.message, error.source)


def _loc_path(loc: Sequence[str | int]) -> str:
    path = ""
    for part in loc:
        if isinstance(part, int):
            path += f"[{part}]"
        elif not path:
            path = str(part)
        else:
            path += key_path(part)
    return path or "(top level)"


_TYPE_NAMES = {
    "string_type": "a string",
    "int_type": "an integer",
    "int_parsing": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "float_parsing": "a number",
    "bool_type": "true or false",
    "bool_parsing": "true or false",
    "dict_type": "a mapping",
    "model_type": "a mapping",
    "model_attributes_type": "a mapping",
    "list_type": "a list",
    "tuple_type": "a list",
    "path_type": "a file path",
}


def _error_message(error: Mapping[str, Any], data: Any) -> str:
    kind = error["type"]
    loc = tuple(error["loc"])
    if kind == "extra_forbidden":
        section = section_at(loc[:-1], data)
        valid = f"; valid keys: {sorted(section.model_fields)}" if section is not None else ""
        if len(loc) == 1:
            valid += (
                f" (the SP-ID sections {list(OLD_FORM_SECTIONS)} may also stand here, for "
                "controller: {type: spid, ...})"
            )
        return f"unknown key {str(loc[-1])!r}{valid}"
    if kind == "missing":
        return "required key is missing"
    if kind in _TYPE_NAMES:
        return f"expected {_TYPE_NAMES[kind]}, got {show(error.get('input'))}"
    if kind == "literal_error":
        return f"{error['msg']}, got {show(error.get('input'))}"
    message = str(error["msg"])
    return message.removeprefix("Value error, ")


def _config_error(error: ValidationError, data: Any, source: str | None) -> ConfigError:
    problems = []
    for item in error.errors(include_url=False):
        subpath = (item.get("ctx") or {}).get("subpath", "")
        # a whole-scenario check names its key by the subpath alone (".horizon" -> horizon)
        path = _loc_path(item["loc"]) + subpath if item["loc"] else subpath.lstrip(".")
        problems.append((path or "(top level)", _error_message(item, data)))
    path, message = problems[0]
    if len(problems) > 1:
        others = "; ".join(f"{p}: {m}" for p, m in problems[1:])
        message += f" (and {len(problems) - 1} more: {others})"
    return ConfigError(path, message, source)
