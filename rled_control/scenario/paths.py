"""Scenario paths: name any field of a scenario by its path, and set it on the scenario's data.

A path is written as the scenario's own errors write it: section and key names joined by
dots, list elements and keys that are not identifiers in brackets::

    horizon
    controller.gains.k_p
    controller.gains.K_v[1]
    controller.estimates.theta_J['joint2.x']
    controller.type
    simulation.noise.position_std
    robot.example_robot_data

Paths work on the plain data of a scenario (``Scenario.model_dump(mode="json")``, which
always has the ``controller:`` form), not on the model's classes, so a field that a later
version of the schema or a newly registered controller adds is a valid path without a change
here. Whether the field exists, and whether the value suits it, is decided by validating the
changed data with :meth:`rled_control.scenario.Scenario.from_dict`, whose errors name the
path (``controller.gains.kp: unknown key 'kp'; valid keys: [...]``).

**The old top-level form.** As a scenario file may give the SP-ID sections ``gains``,
``estimates``, ``bounds`` and ``saturation`` at its top level
(:data:`rled_control.scenario.loading.OLD_FORM_SECTIONS`), a path may start with one of them:
``gains.k_p`` is read as ``controller.gains.k_p``. :attr:`ScenarioPath.text` keeps the path
as written (the table's column is named so); :attr:`ScenarioPath.parts` and
:attr:`ScenarioPath.name` are the scenario's own. The other keys of a controller's section
(``adapt``, ``limit_avoidance``, ``type``) were never top-level keys: a path starting with
one of them is refused with the path to write instead (``controller.adapt``).

:func:`with_values` (:meth:`Scenario.with_values <rled_control.scenario.Scenario.with_values>`)
edits a scenario from Python by the same paths, validated, with errors that name the path.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from rled_control.errors import RLEDControlError

if TYPE_CHECKING:
    from rled_control.scenario.schema import Scenario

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
        parts: its segments in the scenario's ``controller:`` form, a ``str`` per key and an
            ``int`` per list index (``("controller", "gains", "k_p")`` for ``gains.k_p``).
    """

    text: str
    parts: tuple[str | int, ...]

    @classmethod
    def parse(cls, text: str) -> ScenarioPath:
        """Parse ``controller.gains.K_v[1]``-style text (``gains.K_v[1]`` in the old form).

        Raises:
            ScenarioPathError: empty text, a stray character, an index first, or a key of a
                controller's section at the top level that never stood there.
        """
        if not isinstance(text, str) or not text.strip():
            raise ScenarioPathError(
                str(text), "a path names a scenario field, e.g. 'controller.gains.k_p'"
            )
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
                        "'controller.gains.K_v[1]' or "
                        "\"controller.estimates.theta_J['joint2.x']\"",
                    )
            if match.group("name") is not None:
                parts.append(match.group("name"))
            elif match.group("index") is not None:
                parts.append(int(match.group("index")))
            else:
                parts.append(match.group("single") or match.group("double") or "")
            position = match.end()
        return cls(text=stripped, parts=_controller_form(stripped, tuple(parts)))

    @property
    def name(self) -> str:
        """The path in the scenario's own form (``controller.gains.k_p`` for ``gains.k_p``)."""
        return _prefix(self.parts)

    def overlaps(self, other: ScenarioPath) -> bool:
        """Whether one path is the other or lies inside it (``gains`` and ``gains.k_p``)."""
        shorter = min(len(self.parts), len(other.parts))
        return self.parts[:shorter] == other.parts[:shorter]

    def __str__(self) -> str:
        return self.text


def _controller_form(text: str, parts: tuple[str | int, ...]) -> tuple[str | int, ...]:
    """``parts`` with an old-form SP-ID section moved under ``controller``; see the module."""
    from rled_control.scenario import Scenario, controller_types
    from rled_control.scenario.loading import OLD_FORM_SECTIONS

    head = parts[0]
    if head in OLD_FORM_SECTIONS:
        return ("controller", *parts)
    if head in Scenario.model_fields:
        return parts
    controller_keys = {key for entry in controller_types() for key in entry.section.model_fields}
    if head in controller_keys:
        raise ScenarioPathError(
            text,
            f"{head!r} is a key of the controller's section, not of the scenario: write "
            f"'controller.{text}'",
        )
    return parts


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
                "as one number is changed whole (e.g. controller.gains.K_v: [100, 200])",
            )
    return result


def with_values(
    scenario: Scenario, values: Mapping[str, Any], *, source: str | None = None
) -> Scenario:
    """The scenario with each field at a path set to its value, validated again.

    The paths are the sweeps' (module docstring): ``{"controller.gains.alpha": 10,
    "controller.gains.K_v[1]": 900.0, "simulation.mode": "sampled"}``. The changed data is
    validated as a whole by :meth:`Scenario.from_dict <rled_control.scenario.Scenario.from_dict>`
    (the checks that need the arm, such as vector lengths, run when it is resolved).

    Args:
        scenario: the scenario to change (it is not modified).
        values: path → value (plain data, as YAML would give it).
        source: where the values come from, for messages (default: ``with_values``).

    Raises:
        ScenarioPathError: a path is malformed or cannot be followed (it names the path).
        ConfigError: the changed scenario is invalid; ``error.path`` names the field and the
            message the assignment it comes from.
    """
    from rled_control.errors import ConfigError
    from rled_control.scenario.schema import Scenario as ScenarioType

    parsed = [(ScenarioPath.parse(str(path)), value) for path, value in values.items()]
    for i, (first, _) in enumerate(parsed):
        for second, _ in parsed[i + 1 :]:
            if first.overlaps(second):
                raise ScenarioPathError(
                    second.text, f"it sets a field {first.text} sets too; give each field once"
                )
    data: dict[str, Any] = scenario.model_dump(mode="json")
    for path, value in parsed:
        data = set_path(data, path, value)
    try:
        return ScenarioType.from_dict(data)
    except ConfigError as error:
        where = ScenarioPath.parse(error.path) if _parses(error.path) else None
        culprits = [
            f"{path.text} = {value!r}"
            for path, value in parsed
            if where is None or path.overlaps(where)
        ]
        shown = ", ".join(culprits or [f"{path.text} = {value!r}" for path, value in parsed])
        raise ConfigError(
            error.path, f"{error.message} (set by {shown})", source or "with_values"
        ) from None


def _parses(text: str) -> bool:
    try:
        ScenarioPath.parse(text)
    except ScenarioPathError:
        return False
    return True
