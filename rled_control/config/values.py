"""The value types of a scenario config: numbers, per-joint vectors, parameter vectors, paths.

Numbers, vectors and mappings are validated by hand (``PlainValidator``) rather than through
pydantic unions, so an error names the key and the element (``[2]``, ``['joint2.x']``)
instead of the union member pydantic tried. A validator reports an error below the key it
validates through the ``subpath`` of the :class:`~pydantic_core.PydanticCustomError` it raises
(see :func:`config_value_error`); :mod:`rled_control.scenario.loading` appends it to the key's
path.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated, Any

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    PlainSerializer,
    PlainValidator,
    ValidationInfo,
    WithJsonSchema,
)
from pydantic_core import PydanticCustomError

__all__ = [
    "ConfigSection",
    "Damping",
    "Matrix",
    "NonNegativeReal",
    "NonNegativeVector",
    "ParameterVector",
    "PositiveReal",
    "PositiveVector",
    "Real",
    "RealVector",
    "Vector",
    "absolute_path",
    "config_value_error",
    "key_path",
    "show",
]


def show(value: Any) -> str:
    """``repr(value)``, cut to 60 characters, for error messages."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def key_path(key: object) -> str:
    """Path segment of a mapping key: ``.name`` for identifiers, ``['a.b']`` otherwise."""
    text = str(key)
    return f".{text}" if text.isidentifier() else f"[{text!r}]"


def config_value_error(kind: str, message: str, subpath: str = "") -> PydanticCustomError:
    """A validation error with a pre-formatted message, ``subpath`` below the validated key."""
    # The message is pre-formatted; braces are escaped for pydantic's template formatting.
    return PydanticCustomError(
        kind, message.replace("{", "{{").replace("}", "}}"), {"subpath": subpath}
    )


def _to_float(value: Any, subpath: str = "", *, positive: bool = False) -> float:
    """A finite real number from a YAML scalar (numeric strings such as ``1e-3`` accepted)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str | np.number):
        raise config_value_error("number_type", f"expected a number, got {show(value)}", subpath)
    try:
        number = float(value)
    except ValueError:
        raise config_value_error(
            "number_type", f"expected a number, got {show(value)}", subpath
        ) from None
    if not math.isfinite(number):
        raise config_value_error(
            "number_finite", f"expected a finite number, got {show(value)}", subpath
        )
    if positive and not number > 0.0:
        raise config_value_error("number_positive", f"must be > 0, got {number:g}", subpath)
    return number


def _nonnegative(value: Any, subpath: str = "") -> float:
    number = _to_float(value, subpath)
    if number < 0.0:
        raise config_value_error("number_nonnegative", f"must be >= 0, got {number:g}", subpath)
    return number


def _to_vector(
    value: Any, *, positive: bool, scalar: bool, nonnegative: bool = False
) -> float | tuple[float, ...]:
    def element(item: Any, subpath: str = "") -> float:
        if nonnegative:
            return _nonnegative(item, subpath)
        return _to_float(item, subpath, positive=positive)

    if isinstance(value, list | tuple):
        if not value:
            raise config_value_error("vector_empty", "expected a non-empty list of numbers, got []")
        return tuple(element(item, f"[{index}]") for index, item in enumerate(value))
    if scalar:
        try:
            return element(value)
        except PydanticCustomError as error:
            if error.type != "number_type":
                raise
    expected = "a number (used for every joint) or a list of numbers" if scalar else "a list"
    raise config_value_error("vector_type", f"expected {expected}, got {show(value)}")


def _to_vector_or_mapping(value: Any) -> tuple[float, ...] | dict[str, float]:
    if isinstance(value, dict):
        if not value:
            raise config_value_error(
                "mapping_empty", "expected a non-empty mapping {parameter: value}"
            )
        return {str(key): _to_float(item, key_path(key)) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return tuple(_to_float(item, f"[{i}]") for i, item in enumerate(value))
    raise config_value_error(
        "vector_type",
        "expected a list of numbers (in the regressor's parameter order) or a mapping "
        f"{{parameter name: value}}, got {show(value)}",
    )


def _serialize(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_serialize(item) for item in value]
    if isinstance(value, dict):
        return {key: _serialize(item) for key, item in value.items()}
    return value


_SERIALIZER = PlainSerializer(_serialize, return_type=Any)
_NUMBER_SCHEMA = {"type": "number"}
_VECTOR_SCHEMA = {"type": "array", "items": _NUMBER_SCHEMA, "minItems": 1}

#: A finite real number.
Real = Annotated[float, PlainValidator(lambda v: _to_float(v)), WithJsonSchema(_NUMBER_SCHEMA)]
#: A finite number > 0.
PositiveReal = Annotated[
    float,
    PlainValidator(lambda v: _to_float(v, positive=True)),
    WithJsonSchema({"type": "number", "exclusiveMinimum": 0}),
]
#: A finite number >= 0.
NonNegativeReal = Annotated[
    float,
    PlainValidator(lambda v: _nonnegative(v)),
    WithJsonSchema({"type": "number", "minimum": 0}),
]
#: A list of finite numbers (its length is checked against the model when resolving).
Vector = Annotated[
    tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=False, scalar=False)),
    _SERIALIZER,
    WithJsonSchema(_VECTOR_SCHEMA),
]
#: A positive number used for every joint, or one positive number per joint.
PositiveVector = Annotated[
    float | tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=True, scalar=True)),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA]}),
]
#: A number >= 0 used for every joint, or one number >= 0 per joint.
NonNegativeVector = Annotated[
    float | tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=False, scalar=True, nonnegative=True)),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA]}),
]
#: A finite number (of any sign) used for every joint, or one per joint.
RealVector = Annotated[
    float | tuple[float, ...],
    PlainValidator(lambda v: _to_vector(v, positive=False, scalar=True)),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA]}),
]
#: A list of kinematic parameter values in the regressor's order, or {name: value}.
ParameterVector = Annotated[
    tuple[float, ...] | dict[str, float],
    PlainValidator(_to_vector_or_mapping),
    _SERIALIZER,
    WithJsonSchema(
        {"anyOf": [_VECTOR_SCHEMA, {"type": "object", "additionalProperties": _NUMBER_SCHEMA}]}
    ),
]


def _to_matrix(value: Any) -> tuple[tuple[float, ...], ...]:
    if not (isinstance(value, list | tuple) and value):
        raise config_value_error(
            "matrix_type", f"expected a non-empty list of rows of numbers, got {show(value)}"
        )
    rows = []
    for i, row in enumerate(value):
        if not (isinstance(row, list | tuple) and row):
            raise config_value_error(
                "matrix_type", f"expected a non-empty list of numbers, got {show(row)}", f"[{i}]"
            )
        rows.append(tuple(_to_float(x, f"[{i}][{j}]") for j, x in enumerate(row)))
    if len({len(row) for row in rows}) != 1:
        lengths = [len(row) for row in rows]
        raise config_value_error("matrix_rows", f"rows of different lengths {lengths}")
    return tuple(rows)


#: A non-empty list of rows of finite numbers, all rows of one length (their sizes are checked
#: against the model when resolving).
Matrix = Annotated[
    tuple[tuple[float, ...], ...],
    PlainValidator(_to_matrix),
    _SERIALIZER,
    WithJsonSchema({"type": "array", "items": _VECTOR_SCHEMA, "minItems": 1}),
]


def _to_damping(value: Any) -> float | tuple[float, ...] | tuple[tuple[float, ...], ...]:
    if (
        isinstance(value, list | tuple)
        and value
        and all(isinstance(r, list | tuple) for r in value)
    ):
        rows = []
        for i, row in enumerate(value):
            rows.append(tuple(_to_float(x, f"[{i}][{j}]") for j, x in enumerate(row)))
        return tuple(rows)
    return _to_vector(value, positive=True, scalar=True)


#: Viscous damping B: a number (every joint), a diagonal, or a full symmetric matrix.
Damping = Annotated[
    float | tuple[float, ...] | tuple[tuple[float, ...], ...],
    PlainValidator(_to_damping),
    _SERIALIZER,
    WithJsonSchema({"anyOf": [_NUMBER_SCHEMA, _VECTOR_SCHEMA, {"type": "array"}]}),
]


class ConfigSection(BaseModel):
    """Base of every config section: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def absolute_path(value: Any, info: ValidationInfo) -> Any:
    """Make a path absolute against the config file's folder (``context['base_dir']``)."""
    if value is None or not isinstance(value, str | os.PathLike):
        return value
    path = Path(value).expanduser()
    if not path.is_absolute():
        base = (info.context or {}).get("base_dir") or Path.cwd()
        path = Path(base) / path
    return path.resolve()


def absolute_paths(value: Any, info: ValidationInfo) -> Any:
    """A list of paths, each made absolute as by :func:`absolute_path` (other values as given)."""
    if isinstance(value, list | tuple):
        return tuple(absolute_path(item, info) for item in value)
    return value
