"""Loading: strict YAML text or plain data into a validated :class:`Scenario`.

* :func:`parse_yaml` reads YAML with a loader that rejects duplicate keys (PyYAML keeps the
  last one silently) and reports malformed YAML with its line and column.
* :func:`scenario_from_data` validates plain data against the schema and turns pydantic's
  errors into one :class:`~rled_control.errors.ConfigError` whose ``path`` names the offending
  key (``gains.K_v[1]``) and whose message says what is valid (the section's keys for an
  unknown key, the accepted forms for a wrong type).
* :func:`load_scenario` reads a file (relative paths inside it are relative to its folder)
  and, by default, also runs the model-level checks of :meth:`Scenario.resolve`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, get_args

import yaml
from pydantic import BaseModel, ValidationError

from rled_control.errors import ConfigError
from rled_control.scenario.schema import Scenario
from rled_control.scenario.values import key_path, show

__all__ = ["load_scenario", "parse_yaml", "scenario_from_data", "scenario_from_yaml_text"]


class _StrictLoader(yaml.SafeLoader):
    """A YAML loader that rejects duplicate keys (PyYAML keeps the last one silently)."""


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
    """Parse YAML text strictly (duplicate keys are errors); raise ConfigError naming the line."""
    try:
        return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader subclass)
    except _DuplicateKeyError as error:
        raise ConfigError(f"line {error.line}", error.message, source) from None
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
    """Validate a scenario from plain data (see :meth:`Scenario.from_dict`)."""
    if not isinstance(data, dict):
        raise ConfigError(
            "(top level)", f"expected a mapping of sections, got {show(data)}", source
        )
    context = {"base_dir": Path(base_dir).resolve() if base_dir is not None else Path.cwd()}
    try:
        return Scenario.model_validate(data, context=context)
    except ValidationError as error:
        raise _config_error(error, source) from None


def load_scenario(path: str | os.PathLike[str], *, check: bool = True) -> Scenario:
    """Read a scenario YAML file and validate it.

    Args:
        path: the YAML file. Relative paths inside it are relative to its folder.
        check: also run the model-level checks of :meth:`Scenario.resolve` (vector
            lengths, names, bounds, reachability); they load the URDF and the regressor.

    Raises:
        ConfigError: the file is missing or the scenario is invalid (``error.path``).
    """
    file = Path(path).expanduser()
    source = str(path)
    if not file.is_file():
        raise ConfigError("(file)", f"scenario file not found: '{file}'", source)
    scenario = scenario_from_yaml_text(
        file.read_text(encoding="utf-8"), base_dir=file.resolve().parent, source=source
    )
    if check:
        scenario.resolve(source=source)
    return scenario


def _model_at(loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The config section class reached by following ``loc`` from :class:`Scenario`."""
    current: type[BaseModel] | None = Scenario
    for part in loc:
        if isinstance(part, int) or current is None:
            continue
        field = current.model_fields.get(part)
        if field is None:
            return None
        current = _section_type(field.annotation)
    return current


def _section_type(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for argument in get_args(annotation):
        found = _section_type(argument)
        if found is not None:
            return found
    return None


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


def _error_message(error: Mapping[str, Any]) -> str:
    kind = error["type"]
    loc = tuple(error["loc"])
    if kind == "extra_forbidden":
        section = _model_at(loc[:-1])
        valid = f"; valid keys: {sorted(section.model_fields)}" if section is not None else ""
        return f"unknown key {str(loc[-1])!r}{valid}"
    if kind == "missing":
        return "required key is missing"
    if kind in _TYPE_NAMES:
        return f"expected {_TYPE_NAMES[kind]}, got {show(error.get('input'))}"
    if kind == "literal_error":
        return f"{error['msg']}, got {show(error.get('input'))}"
    message = str(error["msg"])
    return message.removeprefix("Value error, ")


def _config_error(error: ValidationError, source: str | None) -> ConfigError:
    problems = []
    for item in error.errors(include_url=False):
        subpath = (item.get("ctx") or {}).get("subpath", "")
        problems.append((_loc_path(item["loc"]) + subpath, _error_message(item)))
    path, message = problems[0]
    if len(problems) > 1:
        others = "; ".join(f"{p}: {m}" for p, m in problems[1:])
        message += f" (and {len(problems) - 1} more: {others})"
    return ConfigError(path, message, source)
