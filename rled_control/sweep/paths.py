"""Scenario paths: name any field of a scenario by its path, and set it on the scenario's data.

A path is written as the scenario's own errors write it: section and key names joined by
dots, list elements and keys that are not identifiers in brackets::

    horizon
    gains.k_p
    gains.K_v[1]
    simulation.noise.position_std
    estimates.theta_J['joint2.x']
    robot.example_robot_data

Paths work on the plain data of a scenario (``Scenario.model_dump(mode="json")``), not on
the model's classes, so a field that a later version of the schema adds (``controller.type``)
is a valid path without a change here. Whether the field exists, and whether the value
suits it, is decided by validating the changed data with
:meth:`rled_control.scenario.Scenario.from_dict`, whose errors name the path.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from rled_control.errors import RLEDControlError

#: A path segment: a name after a dot (or at the start), or a bracketed index or key.
_TOKEN = re.compile(
    r"""(?P<name>[A-Za-z_][A-Za-z0-9_]*)        # a name
      | \[\s*(?P<index>-?\d+)\s*\]               # [3]
      | \[\s*'(?P<single>[^']*)'\s*\]            # ['joint2.x']
      | \[\s*"(?P<double>[^"]*)"\s*\]            # ["joint2.x"]
    """,
    re.VERBOSE,
)


class ScenarioPathError(RLEDControlError, ValueError):
    """A scenario path is malformed, or cannot be followed through the scenario's data.

    Attributes:
        path: the path as written.
        reason: what is wrong with it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


@dataclass(frozen=True)
class ScenarioPath:
    """A parsed scenario path.

    Attributes:
        text: the path as written by the user.
        parts: its segments, a ``str`` per key and an ``int`` per list index.
    """

    text: str
    parts: tuple[str | int, ...]

    @classmethod
    def parse(cls, text: str) -> ScenarioPath:
        """Parse ``gains.K_v[1]``-style text.

        Raises:
            ScenarioPathError: empty text, a stray character, or an index first.
        """
        if not isinstance(text, str) or not text.strip():
            raise ScenarioPathError(str(text), "a path names a scenario field, e.g. 'gains.k_p'")
        parts: list[str | int] = []
        position = 0
        stripped = text.strip()
        while position < len(stripped):
            if parts and stripped[position] == ".":
                position += 1
                match = _TOKEN.match(stripped, position)
                if match is None or match.group("name") is None:
                    raise ScenarioPathError(text, f"expected a field name after '.' at {position}")
            else:
                match = _TOKEN.match(stripped, position)
                if match is None or (match.group("name") is None) == (not parts):
                    raise ScenarioPathError(
                        text,
                        f"unexpected {stripped[position:]!r}; write sections and keys as "
                        "'gains.K_v[1]' or \"estimates.theta_J['joint2.x']\"",
                    )
            if match.group("name") is not None:
                parts.append(match.group("name"))
            elif match.group("index") is not None:
                parts.append(int(match.group("index")))
            else:
                parts.append(match.group("single") or match.group("double") or "")
            position = match.end()
        return cls(text=stripped, parts=tuple(parts))

    def overlaps(self, other: ScenarioPath) -> bool:
        """Whether one path is the other or lies inside it (``gains`` and ``gains.k_p``)."""
        shorter = min(len(self.parts), len(other.parts))
        return self.parts[:shorter] == other.parts[:shorter]

    def __str__(self) -> str:
        return self.text


def _describe(value: Any) -> str:
    if isinstance(value, Mapping):
        return "a section"
    if isinstance(value, list):
        return f"a list of {len(value)} values"
    return f"{type(value).__name__} {value!r}"


def _prefix(parts: Sequence[str | int]) -> str:
    text = ""
    for part in parts:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part.isidentifier():
            text += f".{part}" if text else part
        else:
            text += f"[{part!r}]"
    return text or "(top level)"


def set_path(data: Mapping[str, Any], path: ScenarioPath, value: Any) -> dict[str, Any]:
    """A copy of the scenario data with the field at ``path`` set to ``value``.

    Missing mapping keys (and ``None`` sections such as ``simulation.noise``) are created, so
    that validation decides whether the key exists; list indices must lie inside the list.

    Raises:
        ScenarioPathError: the path runs through a number or a string, or indexes a list out
            of its range or a section with a number.
    """
    result: dict[str, Any] = copy.deepcopy(dict(data))
    container: Any = result
    for depth, part in enumerate(path.parts):
        last = depth == len(path.parts) - 1
        here = _prefix(path.parts[:depth])
        if isinstance(container, dict):
            if isinstance(part, int):
                raise ScenarioPathError(
                    path.text, f"{here} is a section, not a list: name a key, not [{part}]"
                )
            if last:
                container[part] = copy.deepcopy(value)
                break
            if container.get(part) is None:
                container[part] = {}
            container = container[part]
        elif isinstance(container, list):
            if not isinstance(part, int):
                raise ScenarioPathError(
                    path.text, f"{here} is {_describe(container)}: index it as {here}[0]"
                )
            if not -len(container) <= part < len(container):
                raise ScenarioPathError(
                    path.text, f"index {part} is outside {here}, {_describe(container)}"
                )
            if last:
                container[part] = copy.deepcopy(value)
                break
            container = container[part]
        else:
            raise ScenarioPathError(
                path.text,
                f"{here} is {_describe(container)}, which has no field {part!r}; a vector given "
                "as one number is changed whole (e.g. gains.K_v: [100, 200])",
            )
    return result
