"""The building blocks of sweep specs: the base class of every section, and value helpers.

Every section of a spec is a frozen pydantic model whose unknown keys are errors that list the
valid ones (:class:`SpecSection`); values given in Python (numpy scalars, tuples, paths) are
made YAML-native by :func:`plain`, so a spec written out reads back equal.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, model_validator
from pydantic_core import PydanticCustomError

from rled_control.sweep.paths import ScenarioPath, ScenarioPathError


def plain(value: Any) -> Any:
    """A YAML/JSON-native copy of a value (numpy scalars and tuples converted)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(key): plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [plain(item) for item in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def canonical(value: Any) -> str:
    """A value as canonical JSON text (sorted keys), to compare and hash values."""
    return json.dumps(plain(value), sort_keys=True, separators=(",", ":"))


def unique(values: Sequence[Any], what: str) -> None:
    """Refuse a value listed twice (a level run twice would be two equal runs)."""
    seen: set[str] = set()
    for value in values:
        key = canonical(value)
        if key in seen:
            raise PydanticCustomError("duplicate", f"{what} {key} is listed twice")
        seen.add(key)


class SpecSection(BaseModel):
    """Base of every spec section: immutable; an unknown key is an error listing the valid."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, data: Any) -> Any:
        if isinstance(data, Mapping):
            for key in data:
                if key not in cls.model_fields:
                    raise PydanticCustomError(
                        "unknown_key",
                        "unknown key '{key}'; valid keys: {valid}",
                        {"key": str(key), "valid": sorted(cls.model_fields)},
                    )
        return data


def parse_path(path: str) -> ScenarioPath:
    """A scenario path, its syntax errors as validation errors of the spec."""
    try:
        return ScenarioPath.parse(path)
    except ScenarioPathError as error:
        raise PydanticCustomError("path", "{message}", {"message": str(error)}) from None


def is_integer(value: Any) -> bool:
    """Whether a value is an integer (``True`` is not)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def check_levels(values: Sequence[Any], what: str) -> None:
    """Refuse an empty list of levels, or a level listed twice."""
    if not values:
        raise PydanticCustomError("levels", "give at least one value")
    unique(values, what)
