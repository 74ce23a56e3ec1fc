"""Sweep specs: which scenarios to run, over which axes; validated like scenarios.

A sweep starts from one or several **bases**, each a complete scenario, and varies it along
**axes**. A spec is a YAML file (``rled-control sweep SPEC.yaml``) or a :class:`SweepSpec`
built in Python; both validate the same way, and every error is a :class:`SweepSpecError`
whose ``path`` names the offending key (``grid['gains.kp']``, ``bases[1].tip``)::

    name: robustness                   # output folder out/sweeps/<name>/ (default: the bases)
    bases:                             # one or several; the `base` column names them
      - config: ../configs/paper_case1.yaml           # a scenario file, or
      - {robot: ur5, tip: tool0, target: [0.4, 0.2, 0.5]}   # any arm, by the default rules
    seeds: 100                         # seeds 1..100 (or a list: [3, 7, 11])
    kinematic_error: [0.0, 0.1, 0.2]   # relative error levels of the initial θ̂_J
    actuator_error: [0.3]              # ... of the initial L̂, R̂, K̂_E, K̂_N
    targets: 5                         # 5 reachable targets drawn per base (or a list)
    mode: [continuous, sampled]
    grid:                              # any scenario field, every combination
      gains.k_p: [100.0, 200.0]
      simulation.sample_rate: [500.0, 1000.0]
    random:                            # seeded random draws, each crossed with the grid
      count: 20
      seed: 0
      axes:
        gains.alpha: {uniform: [2.0, 8.0]}
        gains.K_v: {log_uniform: [100.0, 10000.0]}
    overrides: {horizon: 5.0}          # fixed changes to every run

The runs are every combination of the bases, the targets, the named axes (``seeds``,
``kinematic_error``, ``actuator_error``, ``mode``), the grid and the random draws. What each
named axis means is in :mod:`rled_control.sweep.plan`; a path is as in
:mod:`rled_control.sweep.paths`. Relative paths in a spec file are relative to its folder.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from rled_control.errors import ConfigError
from rled_control.sweep.paths import ScenarioPath, ScenarioPathError

__all__ = [
    "ArmBase",
    "ConfigBase",
    "Distribution",
    "RandomSampling",
    "ScenarioBase",
    "SweepSpec",
    "SweepSpecError",
    "load_sweep_spec",
]

#: Default parent of a sweep's output folder.
DEFAULT_OUT_ROOT = Path("out") / "sweeps"


class SweepSpecError(ConfigError):
    """A sweep spec is invalid; ``path`` names the offending key, ``source`` the file."""


def _plain(value: Any) -> Any:
    """A YAML/JSON-native copy of a value (numpy scalars and tuples converted)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(item) for item in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def _canonical(value: Any) -> str:
    return json.dumps(_plain(value), sort_keys=True, separators=(",", ":"))


def _unique(values: Sequence[Any], what: str) -> None:
    seen: set[str] = set()
    for value in values:
        key = _canonical(value)
        if key in seen:
            raise PydanticCustomError("duplicate", f"{what} {key} is listed twice")
        seen.add(key)


def _absolute(value: Any, info: ValidationInfo) -> Any:
    if value is None or not isinstance(value, str | os.PathLike):
        return value
    path = Path(value).expanduser()
    if not path.is_absolute():
        path = Path((info.context or {}).get("base_dir") or Path.cwd()) / path
    return path.resolve()


class _Spec(BaseModel):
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


# ---------------------------------------------------------------------------- bases
class ConfigBase(_Spec):
    """A base scenario from a scenario YAML file.

    Attributes:
        config: the file; relative to the spec file's folder.
        name: the ``base`` column's value (default: the file's stem).
    """

    config: Path
    name: str | None = None

    _absolute_config = field_validator("config", mode="before")(_absolute)

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        return self.name or self.config.stem


class ScenarioBase(_Spec):
    """A base scenario given inline (YAML mapping) or, in Python, as a ``Scenario``.

    Attributes:
        scenario: the scenario's data (``Scenario.model_dump(mode="json")``).
        name: the ``base`` column's value (default: the scenario's name).
    """

    scenario: dict[str, Any]
    name: str | None = None

    @field_validator("scenario", mode="before")
    @classmethod
    def _scenario_data(cls, value: Any, info: ValidationInfo) -> Any:
        from rled_control.scenario import Scenario

        if isinstance(value, Scenario):
            return value.model_dump(mode="json")
        if not isinstance(value, Mapping):
            raise PydanticCustomError("scenario_type", "expected a scenario mapping")
        base_dir = (info.context or {}).get("base_dir")
        try:
            return Scenario.from_dict(dict(value), base_dir=base_dir).model_dump(mode="json")
        except ConfigError as error:
            raise PydanticCustomError(
                "scenario", "{message}", {"message": str(error), "subpath": "." + error.path}
            ) from None

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        return self.name or str(self.scenario.get("name") or "scenario")


class ArmBase(_Spec):
    """A base scenario for any arm, by the rules of :func:`rled_control.builder.scenario_from_arm`.

    Attributes:
        robot: an ``example-robot-data`` robot (or ``urdf``).
        urdf: a URDF file (or ``robot``); relative to the spec file's folder.
        tip: the tip frame.
        target: X_d, one value per task axis (not needed with ``targets``).  # [m]
        task_axes: the task axes, e.g. ``"xy"``.
        gravity: gravity in the base frame.  # [m/s²]
        q0: the start joint positions (default: the builder's rule).  # [rad] or [m]
        name: the ``base`` column's value (default: ``<robot>_<tip>``).
    """

    robot: str | None = None
    urdf: Path | None = None
    tip: str
    target: tuple[float, ...] | None = None
    task_axes: str = "xyz"
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    q0: tuple[float, ...] | None = None
    name: str | None = None

    _absolute_urdf = field_validator("urdf", mode="before")(_absolute)

    @model_validator(mode="after")
    def _one_source(self) -> ArmBase:
        if (self.robot is None) == (self.urdf is None):
            raise PydanticCustomError(
                "arm_source", "give exactly one of 'robot' (example-robot-data) or 'urdf'"
            )
        return self

    @property
    def label(self) -> str:
        """The ``base`` column's value."""
        source = self.robot if self.robot is not None else Path(str(self.urdf)).stem
        return self.name or f"{source}_{self.tip}"


_BASE_TAGS = {"config-base": ConfigBase, "scenario-base": ScenarioBase, "arm-base": ArmBase}


def _base_kind(value: Any) -> str | None:
    if isinstance(value, ConfigBase | ScenarioBase | ArmBase):
        return {ConfigBase: "config-base", ScenarioBase: "scenario-base", ArmBase: "arm-base"}[
            type(value)
        ]
    if isinstance(value, Mapping):
        if "config" in value:
            return "config-base"
        if "scenario" in value:
            return "scenario-base"
        if "robot" in value or "urdf" in value:
            return "arm-base"
    return None


#: One base: a scenario file, an inline scenario, or an arm.
Base = Annotated[
    Annotated[ConfigBase, Tag("config-base")]
    | Annotated[ScenarioBase, Tag("scenario-base")]
    | Annotated[ArmBase, Tag("arm-base")],
    Discriminator(
        _base_kind,
        custom_error_type="base_kind",
        custom_error_message=(
            "a base is {config: FILE}, {scenario: {...}} or {robot: NAME | urdf: FILE, "
            "tip: FRAME, target: [...]}"
        ),
    ),
]


# ---------------------------------------------------------------------------- random draws
class Distribution(_Spec):
    """The distribution of one randomly drawn axis: exactly one of the fields.

    Attributes:
        uniform: ``[low, high]``, uniform.
        log_uniform: ``[low, high]`` with ``0 < low``, uniform in the logarithm.
        integers: ``[low, high]``, uniform integers, both ends included.
        choice: values, each as likely.
    """

    uniform: tuple[float, float] | None = None
    log_uniform: tuple[float, float] | None = None
    integers: tuple[int, int] | None = None
    choice: tuple[Any, ...] | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> Distribution:
        given = [name for name in type(self).model_fields if getattr(self, name) is not None]
        if len(given) != 1:
            raise PydanticCustomError(
                "distribution",
                "give exactly one of uniform, log_uniform, integers, choice; got {given}",
                {"given": given},
            )
        for name in ("uniform", "log_uniform", "integers"):
            bounds = getattr(self, name)
            if bounds is not None and not bounds[0] < bounds[1]:
                raise PydanticCustomError(
                    "distribution", "{name}: low {low} must be below high {high}",
                    {"name": name, "low": bounds[0], "high": bounds[1]},
                )  # fmt: skip
        if self.log_uniform is not None and not self.log_uniform[0] > 0.0:
            raise PydanticCustomError("distribution", "log_uniform: low must be > 0")
        if self.choice is not None:
            if not self.choice:
                raise PydanticCustomError("distribution", "choice: give at least one value")
            _unique(self.choice, "choice")
        return self

    def draw(self, rng: np.random.Generator) -> Any:
        """One value drawn with ``rng``."""
        if self.uniform is not None:
            return float(rng.uniform(*self.uniform))
        if self.log_uniform is not None:
            low, high = (math.log(v) for v in self.log_uniform)
            return float(math.exp(rng.uniform(low, high)))
        if self.integers is not None:
            return int(rng.integers(self.integers[0], self.integers[1], endpoint=True))
        choices = self.choice or ()
        return _plain(choices[int(rng.integers(len(choices)))])

    def extremes(self) -> tuple[Any, ...]:
        """The values that bound the draws (the ends of a range, or every choice)."""
        bounds = self.uniform or self.log_uniform or self.integers
        return tuple(bounds) if bounds is not None else tuple(_plain(self.choice or ()))


class RandomSampling(_Spec):
    """Seeded random draws of scenario fields; each draw is crossed with the grid.

    Draw k of axis ``path`` uses ``numpy.random.default_rng([seed, k])``, the axes in their
    order, so adding draws (a larger ``count``) keeps the first ones.

    Attributes:
        count: number of draws.
        seed: seed of the draws.
        axes: scenario path → distribution.
    """

    count: int = Field(ge=1)
    seed: int = 0
    axes: dict[str, Distribution]

    @field_validator("axes")
    @classmethod
    def _paths(cls, axes: dict[str, Distribution]) -> dict[str, Distribution]:
        if not axes:
            raise PydanticCustomError("axes", "give at least one path: distribution")
        for path in axes:
            _parse(path)
        return axes

    def draws(self) -> tuple[dict[str, Any], ...]:
        """The drawn values, one ``{path: value}`` per draw."""
        draws = []
        for index in range(self.count):
            rng = np.random.default_rng([self.seed, index])
            draws.append({path: law.draw(rng) for path, law in self.axes.items()})
        return tuple(draws)


def _parse(path: str) -> ScenarioPath:
    try:
        return ScenarioPath.parse(path)
    except ScenarioPathError as error:
        raise PydanticCustomError("path", "{message}", {"message": str(error)}) from None


# ---------------------------------------------------------------------------- the spec
Mode = Literal["continuous", "sampled"]
RelativeError = Annotated[float, Field(ge=0.0, lt=1.0)]


class SweepSpec(_Spec):
    """A sweep: bases, axes, and where the results go.

    Attributes:
        name: the sweep's name (default: the bases' names joined by ``+``).
        description: free text.
        bases: the base scenarios (column ``base``).
        seeds: ``N`` for seeds 1..N, or a list of seeds (column ``seed``).
        kinematic_error: relative error levels of the initial θ̂_J (column of that name).
        actuator_error: relative error levels of the initial L̂, R̂, K̂_E, K̂_N.
        targets: ``K`` reachable targets drawn per base, or a list of targets (columns
            ``target`` (index) and ``target_<axis>``).
        targets_seed: seed of the drawn targets.
        mode: simulation modes (column ``mode``).
        grid: scenario path → values; every combination is run (a column per path).
        random: seeded random draws of scenario paths (column ``draw`` and one per path).
        overrides: scenario path → value, applied to every run.
        tolerance: error band of the settling time and of "reached".  # [m]
        out: output folder (default ``out/sweeps/<name>/``).
    """

    name: str | None = None
    description: str | None = None
    bases: tuple[Base, ...]
    seeds: int | tuple[int, ...] | None = None
    kinematic_error: tuple[RelativeError, ...] | None = None
    actuator_error: tuple[RelativeError, ...] | None = None
    targets: int | tuple[tuple[float, ...], ...] | None = None
    targets_seed: int = 0
    mode: tuple[Mode, ...] | None = None
    grid: dict[str, tuple[Any, ...]] = Field(default_factory=dict)
    random: RandomSampling | None = None
    overrides: dict[str, Any] = Field(default_factory=dict)
    tolerance: float = Field(default=1e-3, gt=0.0)  # [m]
    out: Path | None = None

    _absolute_out = field_validator("out", mode="before")(_absolute)

    @field_validator("bases")
    @classmethod
    def _distinct_bases(cls, bases: tuple[Any, ...]) -> tuple[Any, ...]:
        if not bases:
            raise PydanticCustomError("bases", "give at least one base")
        labels = [base.label for base in bases]
        for label in labels:
            if labels.count(label) > 1:
                raise PydanticCustomError(
                    "bases", "two bases are named '{label}'; give each a distinct 'name'",
                    {"label": label},
                )  # fmt: skip
        return bases

    @field_validator("seeds", mode="before")
    @classmethod
    def _seeds(cls, seeds: Any) -> Any:
        if seeds is None:
            return None
        if _is_integer(seeds):
            if seeds < 1:
                raise PydanticCustomError(
                    "seeds", "a seed count must be >= 1, got {n}", {"n": seeds}
                )
            return seeds
        if isinstance(seeds, list | tuple) and all(_is_integer(seed) for seed in seeds):
            _levels(seeds, "seed")
            return tuple(int(seed) for seed in seeds)
        raise PydanticCustomError(
            "seeds", "expected a count N (seeds 1..N) or a list of integer seeds, got {value}",
            {"value": _plain(seeds)},
        )  # fmt: skip

    @field_validator("kinematic_error", "actuator_error", "mode")
    @classmethod
    def _named_levels(cls, levels: tuple[Any, ...] | None) -> tuple[Any, ...] | None:
        if levels is not None:
            _levels(levels, "level")
        return levels

    @field_validator("targets", mode="before")
    @classmethod
    def _targets(cls, targets: Any) -> Any:
        if targets is None:
            return None
        if _is_integer(targets):
            if targets < 1:
                raise PydanticCustomError("targets", "a target count must be >= 1")
            return targets
        if isinstance(targets, list | tuple) and all(
            isinstance(target, list | tuple)
            and target
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in target)
            for target in targets
        ):
            _levels(targets, "target")
            return tuple(tuple(float(x) for x in target) for target in targets)
        raise PydanticCustomError(
            "targets",
            "expected a count K (targets drawn per base) or a list of targets, each a list of "
            "numbers [m], got {value}",
            {"value": _plain(targets)},
        )

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_levels(cls, grid: Any) -> Any:
        if isinstance(grid, Mapping):
            for path, values in grid.items():
                _parse(str(path))
                if not isinstance(values, list | tuple):
                    raise PydanticCustomError(
                        "grid", "{path}: expected a list of values, got {value}",
                        {"path": str(path), "value": values},
                    )  # fmt: skip
                _levels(values, f"{path}: value")
            return {str(path): tuple(_plain(v) for v in values) for path, values in grid.items()}
        return grid

    @field_validator("overrides", mode="before")
    @classmethod
    def _override_paths(cls, overrides: Any) -> Any:
        if isinstance(overrides, Mapping):
            for path in overrides:
                _parse(str(path))
            return {str(path): _plain(value) for path, value in overrides.items()}
        return overrides

    @model_validator(mode="after")
    def _paths_apart(self) -> SweepSpec:
        stages = [("overrides", p) for p in self.overrides] + [("grid", p) for p in self.grid]
        stages += [("random.axes", p) for p in (self.random.axes if self.random else {})]
        parsed = [(where, ScenarioPath.parse(path)) for where, path in stages]
        for i, (where_a, a) in enumerate(parsed):
            for where_b, b in parsed[i + 1 :]:
                if a.overlaps(b):
                    raise PydanticCustomError(
                        "paths",
                        "{a} (in {wa}) and {b} (in {wb}) set the same field; give each field once",
                        {"a": a.text, "wa": where_a, "b": b.text, "wb": where_b},
                    )
        return self

    # ------------------------------------------------------------------ derived values
    @property
    def sweep_name(self) -> str:
        """The sweep's name: ``name``, or the bases' names joined by ``+``."""
        return self.name or "+".join(base.label for base in self.bases)

    @property
    def out_dir(self) -> Path:
        """The output folder: ``out``, or ``out/sweeps/<name>/``."""
        return self.out if self.out is not None else DEFAULT_OUT_ROOT / self.sweep_name

    @property
    def seed_levels(self) -> tuple[int, ...] | None:
        """The seeds: 1..N for a count N."""
        if isinstance(self.seeds, int):
            return tuple(range(1, self.seeds + 1))
        return self.seeds

    # ------------------------------------------------------------------ YAML
    @classmethod
    def from_dict(
        cls,
        data: Any,
        *,
        base_dir: str | os.PathLike[str] | None = None,
        source: str | None = None,
    ) -> SweepSpec:
        """Validate a spec from plain data (as parsed from YAML).

        Args:
            data: the spec mapping.
            base_dir: folder that relative paths are relative to (default: the current one).
            source: the data's origin (a file name) for error messages.

        Raises:
            SweepSpecError: an unknown key, a wrong type or a bad value (``error.path``).
        """
        if not isinstance(data, Mapping):
            raise SweepSpecError("(top level)", f"expected a mapping, got {data!r}", source)
        context = {"base_dir": Path(base_dir).resolve() if base_dir is not None else Path.cwd()}
        try:
            return cls.model_validate(dict(data), context=context)
        except ValidationError as error:
            raise _spec_error(error, source) from None

    def to_yaml(self) -> str:
        """The spec as YAML that :meth:`from_dict` reads back to an equal spec."""
        data = _plain(self.model_dump(mode="json", exclude_none=True))
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)


def _is_integer(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _levels(values: Sequence[Any], what: str) -> None:
    if not values:
        raise PydanticCustomError("levels", "give at least one value")
    _unique(values, what)


def _location(loc: Sequence[str | int]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part in _BASE_TAGS:
            continue
        elif part.isidentifier():
            text += f".{part}" if text else part
        else:
            text += f"[{part!r}]"
    return text or "(top level)"


#: Messages of pydantic's type errors, in the words of the scenario's errors.
_EXPECTED = {
    "tuple_type": "expected a list",
    "list_type": "expected a list",
    "dict_type": "expected a mapping",
    "float_type": "expected a number",
    "float_parsing": "expected a number",
    "int_type": "expected an integer",
    "int_parsing": "expected an integer",
    "int_from_float": "expected an integer",
    "string_type": "expected a string",
    "bool_type": "expected true or false",
    "path_type": "expected a file path",
}


def _spec_error(error: ValidationError, source: str | None) -> SweepSpecError:
    item = error.errors(include_url=False)[0]
    context = item.get("ctx") or {}
    path = _location(item["loc"])
    if item["type"] == "unknown_key":
        path = _location([*item["loc"], context["key"]])
    elif item["type"] == "missing":
        return SweepSpecError(path, "required key is missing", source)
    elif item["type"] == "scenario":
        path += context.get("subpath", "")
        return SweepSpecError(path, str(context.get("message", "")).split(": ", 1)[-1], source)
    message = _EXPECTED.get(item["type"]) or str(item["msg"]).removeprefix("Value error, ")
    shown = repr(item.get("input"))
    if (item["type"] in _EXPECTED or item["type"] == "literal_error") and len(shown) <= 60:
        message += f", got {shown}"
    return SweepSpecError(path, message, source)


def load_sweep_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep spec file; relative paths in it are relative to its folder.

    Raises:
        SweepSpecError: the file is missing, is not YAML, or the spec is invalid.
    """
    file = Path(path).expanduser()
    if not file.is_file():
        raise SweepSpecError("(file)", f"sweep spec not found: '{file}'", str(path))
    try:
        data = yaml.safe_load(file.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        raise SweepSpecError("(yaml)", f"malformed YAML: {error}", str(path)) from None
    return SweepSpec.from_dict(data, base_dir=file.resolve().parent, source=str(path))
