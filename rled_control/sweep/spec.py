"""Sweep specs: which scenarios to run, over which axes; validated like scenarios.

A sweep starts from one or several **bases**, each a complete scenario, and varies it along
**axes**. A spec is a YAML file (``rled-control sweep SPEC.yaml``) or a :class:`SweepSpec`
built in Python; both validate the same way, and every error is a :class:`SweepSpecError`
whose ``path`` names the offending key (``grid['controller.gains.kp']``, ``bases[1].tip``)::

    name: robustness                   # output folder out/sweeps/<name>/ (default: the bases)
    bases:                             # one or several; the `base` column names them
      - config: ../configs/paper_case1.yaml           # a scenario file, or
      - {robot: ur5, tip: tool0, target: [0.4, 0.2, 0.5]}   # any arm, by the default rules
    seeds: 100                         # seeds 1..100 (or a list: [3, 7, 11])
    kinematic_error: [0.0, 0.1, 0.2]   # relative error levels of the initial θ̂_J
    actuator_error: [0.3]              # ... of the initial L̂, R̂, K̂_E, K̂_N
    targets: 5                         # 5 reachable targets drawn per base (or a list)
    mode: [continuous, sampled]
    controllers: [spid, ta_pd, task_space_pd]  # each derived from the SP-ID base (column)
    plugins: [../examples/task_space_pd.py]    # imported first, here and on every worker
    grid:                              # any scenario field, every combination
      controller.gains.k_p: [100.0, 200.0]
      simulation.sample_rate: [500.0, 1000.0]
    random:                            # seeded random draws, each crossed with the grid
      count: 20
      seed: 0
      axes:
        controller.gains.alpha: {uniform: [2.0, 8.0]}
        controller.gains.K_v: {log_uniform: [100.0, 10000.0]}
    overrides: {horizon: 5.0, simulation.max_wall_time: 60.0}   # fixed changes to every run
    collisions: true                   # check each run for self-collisions (the default)

The runs are every combination of the bases, the targets, the named axes (``seeds``,
``kinematic_error``, ``actuator_error``, ``mode``), the grid and the random draws. What each
named axis means is in :mod:`rled_control.sweep.recipe`; a path is as in
:mod:`rled_control.sweep.paths` (the SP-ID sections may be named in the old top-level form,
``gains.k_p`` for ``controller.gains.k_p``, as in a scenario file; the controller itself is a
field too, ``controller.type`` or the whole ``controller`` section). Relative paths in a spec
file are relative to its folder.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import Field, ValidationError, ValidationInfo, field_validator, model_validator
from pydantic_core import PydanticCustomError

from rled_control.config.values import absolute_path
from rled_control.errors import ConfigError
from rled_control.support.safe_yaml import load_yaml
from rled_control.sweep.bases import BASE_TAGS, ArmBase, Base, ConfigBase, ScenarioBase
from rled_control.sweep.fields import (
    SpecSection,
    check_levels,
    is_integer,
    parse_path,
    plain,
)
from rled_control.sweep.paths import ScenarioPath
from rled_control.sweep.sampling import Distribution, RandomSampling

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


# ---------------------------------------------------------------------------- the spec
Mode = Literal["continuous", "sampled"]
RelativeError = Annotated[float, Field(ge=0.0, lt=1.0)]


class SweepSpec(SpecSection):
    """A sweep: bases, axes, and where the results go.

    Attributes:
        name: the sweep's name (default: the bases' names joined by ``+``).
        description: free text.
        plugins: plug-ins to import first, here and on every worker (files, relative to the
            spec's folder, or module names; :mod:`rled_control.config.plugins`).
        bases: the base scenarios (column ``base``).
        controllers: registered controller types, each run on every point (column
            ``controller``): each derived from the SP-ID base, after the error axes redraw
            its estimates, by its rule (``from_spid``, as ``rled-control compare`` does).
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
        collisions: check each run for self-collisions (the ``self_collision`` columns), as
            ``rled-control run`` does; it loads the URDF's collision meshes and checks the
            record on a 100 Hz grid (measured: 0.05-0.09 s per 10 s run of a UR5, nothing
            without collision geometry), so a large sweep may turn it off.
        out: output folder (default ``out/sweeps/<name>/``).
    """

    name: str | None = None
    description: str | None = None
    plugins: tuple[str, ...] = ()
    bases: tuple[Base, ...]
    controllers: tuple[str, ...] | None = None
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
    collisions: bool = True
    out: Path | None = None

    _absolute_out = field_validator("out", mode="before")(absolute_path)

    @field_validator("plugins", mode="before")
    @classmethod
    def _plugin_sources(cls, plugins: Any, info: ValidationInfo) -> Any:
        from rled_control.config.plugins import plugin_source

        if isinstance(plugins, str):
            plugins = [plugins]
        if not isinstance(plugins, list | tuple) or not all(isinstance(p, str) for p in plugins):
            raise PydanticCustomError(
                "plugins", "expected a list of plug-ins (.py files or module names)"
            )
        base_dir = (info.context or {}).get("base_dir")
        return tuple(plugin_source(p, Path(base_dir) if base_dir else None) for p in plugins)

    @field_validator("controllers")
    @classmethod
    def _controller_levels(cls, controllers: tuple[str, ...] | None) -> tuple[str, ...] | None:
        if controllers is not None:
            if not controllers:
                raise PydanticCustomError("controllers", "name at least one controller")
            check_levels(controllers, "controller")
        return controllers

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
        if is_integer(seeds):
            if seeds < 1:
                raise PydanticCustomError(
                    "seeds", "a seed count must be >= 1, got {n}", {"n": seeds}
                )
            return seeds
        if isinstance(seeds, list | tuple) and all(is_integer(seed) for seed in seeds):
            check_levels(seeds, "seed")
            return tuple(int(seed) for seed in seeds)
        raise PydanticCustomError(
            "seeds", "expected a count N (seeds 1..N) or a list of integer seeds, got {value}",
            {"value": plain(seeds)},
        )  # fmt: skip

    @field_validator("kinematic_error", "actuator_error", "mode")
    @classmethod
    def _named_levels(cls, levels: tuple[Any, ...] | None) -> tuple[Any, ...] | None:
        if levels is not None:
            check_levels(levels, "level")
        return levels

    @field_validator("targets", mode="before")
    @classmethod
    def _targets(cls, targets: Any) -> Any:
        if targets is None:
            return None
        if is_integer(targets):
            if targets < 1:
                raise PydanticCustomError("targets", "a target count must be >= 1")
            return targets
        if isinstance(targets, list | tuple) and all(
            isinstance(target, list | tuple)
            and target
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in target)
            for target in targets
        ):
            check_levels(targets, "target")
            return tuple(tuple(float(x) for x in target) for target in targets)
        raise PydanticCustomError(
            "targets",
            "expected a count K (targets drawn per base) or a list of targets, each a list of "
            "numbers [m], got {value}",
            {"value": plain(targets)},
        )

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_levels(cls, grid: Any) -> Any:
        if isinstance(grid, Mapping):
            for path, values in grid.items():
                parse_path(str(path))
                if not isinstance(values, list | tuple):
                    raise PydanticCustomError(
                        "grid", "{path}: expected a list of values, got {value}",
                        {"path": str(path), "value": values},
                    )  # fmt: skip
                check_levels(values, f"{path}: value")
            return {str(path): tuple(plain(v) for v in values) for path, values in grid.items()}
        return grid

    @field_validator("overrides", mode="before")
    @classmethod
    def _override_paths(cls, overrides: Any) -> Any:
        if isinstance(overrides, Mapping):
            for path in overrides:
                parse_path(str(path))
            return {str(path): plain(value) for path, value in overrides.items()}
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
        data = plain(self.model_dump(mode="json", exclude_none=True))
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, allow_unicode=True)


def _location(loc: Sequence[str | int]) -> str:
    text = ""
    for part in loc:
        if isinstance(part, int):
            text += f"[{part}]"
        elif part in BASE_TAGS:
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
        data = load_yaml(file.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        raise SweepSpecError("(yaml)", f"malformed YAML: {error}", str(path)) from None
    return SweepSpec.from_dict(data, base_dir=file.resolve().parent, source=str(path))
