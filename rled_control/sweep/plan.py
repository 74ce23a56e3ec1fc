"""Planning a sweep: every run of a spec, with its inputs, its columns and a stable id.

:func:`plan_sweep` loads each base once, draws the targets, checks every axis against every
base *before anything runs* (each path value is set on the base scenario and validated with
:meth:`rled_control.scenario.Scenario.from_dict`, so a typo names its path and the valid
keys), and lists the runs: every combination of base, target, ``kinematic_error``,
``actuator_error``, ``mode``, grid point, controller, random draw and seed, in that order (the
seed varies fastest).

A run's id is a hash of everything that makes the run: the base (its name and its scenario
data or arm), the named inputs, the path values (by the scenario's own path, so
``gains.k_p`` and ``controller.gains.k_p`` are one field), the tolerance and whether
collisions are checked. It does not
depend on the run's place in the plan, on the spec's order of keys or on the workers, so
re-running a spec (or a larger one) into the same folder finds the runs already done.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rled_control.errors import ConfigError, RLEDControlError, UnknownFrameError, UnknownJointError
from rled_control.sweep.paths import ScenarioPath, ScenarioPathError, set_path
from rled_control.sweep.recipe import (
    ArmRecipe,
    BaseRecipe,
    RedrawError,
    RunInputs,
    ScenarioRecipe,
    arm_of,
    overlaps_named,
    redrawn_controllers,
    scenario_data,
)
from rled_control.sweep.spec import ArmBase, ConfigBase, SweepSpec, SweepSpecError
from rled_control.sweep.targets import TargetDrawError, draw_targets

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.scenario import Scenario

#: Length of a run id (hex digits of a SHA-256).
RUN_ID_LENGTH = 16


@dataclass(frozen=True)
class PlannedRun:
    """One run of a sweep: what a worker needs to build and simulate it.

    Attributes:
        run_id: stable id, a hash of the run's inputs.
        index: place in the plan (the table's order).
        base: the base's name.
        recipe: the base scenario.
        inputs: the named inputs.
        overrides: ``(path, value)`` of the spec's overrides, grid point and draw, by path.
        columns: ``(column, value)`` of the run's input columns, in the table's order.
        tolerance: error band of the settling time.  # [m]
        collisions: whether the row checks the run for self-collisions.
        plugins: the plug-ins the worker imports before building the run (the spec's).
    """

    run_id: str
    index: int
    base: str
    recipe: BaseRecipe
    inputs: RunInputs
    overrides: tuple[tuple[str, Any], ...]
    columns: tuple[tuple[str, Any], ...]
    tolerance: float
    collisions: bool = True
    plugins: tuple[str, ...] = ()


@dataclass(frozen=True)
class SweepPlan:
    """Every run of a spec.

    Attributes:
        spec: the spec.
        runs: the runs, in the table's order.
        input_columns: the input columns of the table, in order.
        axes: the input columns with more than one level (the report groups by them).
    """

    spec: SweepSpec
    runs: tuple[PlannedRun, ...]
    input_columns: tuple[str, ...]
    axes: tuple[str, ...]


@dataclass(frozen=True)
class _LoadedBase:
    label: str
    recipe: BaseRecipe
    data: dict[str, Any]
    arm: ArmModel
    start_position: np.ndarray

    @property
    def redraws(self) -> bool:
        """Whether the error axes redraw this base's estimates (an arm base is rebuilt)."""
        return isinstance(self.recipe, ScenarioRecipe)


def _cell(value: Any) -> Any:
    """A table cell: scalars as they are, vectors and mappings as JSON text."""
    if isinstance(value, list | tuple | dict):
        return json.dumps(value, sort_keys=True)
    return value


def run_id(
    base: str,
    recipe: BaseRecipe,
    inputs: RunInputs,
    overrides: Sequence[tuple[str, Any]],
    tolerance: float,
    collisions: bool = True,
) -> str:
    """The stable id of a run: a hash of its inputs (see the module docstring)."""
    paths = sorted((ScenarioPath.parse(path).name, value) for path, value in overrides)
    named = dataclasses.asdict(inputs)
    if named.get("controller") is None:  # the ids of sweeps without a controllers axis
        named.pop("controller")
    payload = {
        "base": base,
        "recipe": dataclasses.asdict(recipe),
        "inputs": named,
        "overrides": [[path, value] for path, value in paths],
        "tolerance": tolerance,
        "collisions": collisions,
    }
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:RUN_ID_LENGTH]


# ---------------------------------------------------------------------------- bases
def _load_base(index: int, base: Any, spec: SweepSpec) -> _LoadedBase:
    from rled_control.scenario import Scenario, load_scenario

    where = f"bases[{index}]"
    if isinstance(base, ArmBase):
        return _load_arm_base(where, base, spec)
    try:
        if isinstance(base, ConfigBase):
            where += ".config"
            scenario = load_scenario(base.config, check=False)
            try:
                resolved = scenario.resolve(source=str(base.config))
            except ConfigError:
                load_scenario(base.config)  # the same error, its path as the file spells it
                raise
        else:
            where += ".scenario"
            scenario = Scenario.from_dict(base.scenario)
            resolved = scenario.resolve()
    except ConfigError as error:
        raise SweepSpecError(where, str(error)) from None
    return _LoadedBase(
        label=base.label,
        recipe=ScenarioRecipe.of(scenario),
        data=scenario.model_dump(mode="json"),
        arm=resolved.arm,
        start_position=resolved.arm.position(resolved.q0),
    )


def _load_arm_base(where: str, base: ArmBase, spec: SweepSpec) -> _LoadedBase:
    from rled_control.design.from_arm import start_configuration
    from rled_control.scenario import Scenario

    recipe = ArmRecipe(
        robot=base.robot,
        urdf=None if base.urdf is None else str(base.urdf),
        tip=base.tip,
        task_axes=base.task_axes,
        gravity=base.gravity,
        q0=base.q0,
        target=base.target,
        locked_joints=tuple(sorted(base.locked_joints.items())),
        package_dirs=tuple(str(path) for path in base.package_dirs),
        composite=base.composite,
        path=base.path,
    )
    try:
        arm = arm_of(recipe)
    except UnknownFrameError as error:
        raise SweepSpecError(f"{where}.tip", str(error)) from None
    except UnknownJointError as error:
        raise SweepSpecError(f"{where}.locked_joints", str(error)) from None
    except RLEDControlError as error:
        field = "robot" if base.robot is not None else "urdf"
        raise SweepSpecError(f"{where}.{field}", str(error)) from None
    if base.target is None and spec.targets is None:
        raise SweepSpecError(
            f"{where}.target", "give the arm's target, or draw targets for it (targets: K)"
        )
    start = np.asarray(base.q0, dtype=float) if base.q0 is not None else start_configuration(arm)
    if start.shape != (arm.n,):
        raise SweepSpecError(f"{where}.q0", f"expected {arm.n} values, one per joint")
    target = base.target if base.target is not None else tuple(arm.position(start) + 0.1)
    try:
        data = scenario_data(recipe, RunInputs(target=target), ())
        if base.target is not None:
            Scenario.from_dict(data).resolve()  # the arm's own target must be reachable
    except (ConfigError, RLEDControlError) as error:
        raise SweepSpecError(f"{where}.target", str(error)) from None
    return _LoadedBase(base.label, recipe, data, arm, arm.position(start))


def _targets(base: _LoadedBase, spec: SweepSpec) -> list[tuple[float, ...] | None]:
    if spec.targets is None:
        return [None]
    if isinstance(spec.targets, int):
        try:
            return list(
                draw_targets(base.arm, base.start_position, spec.targets, spec.targets_seed)
            )
        except TargetDrawError as error:
            raise SweepSpecError("targets", f"base {base.label!r}: {error}") from None
    for k, target in enumerate(spec.targets):
        if len(target) != base.arm.m:
            raise SweepSpecError(
                f"targets[{k}]",
                f"expected {base.arm.m} values (task axes '{base.arm.task_axes}' of base "
                f"{base.label!r}), got {len(target)}",
            )
    return list(spec.targets)


# ---------------------------------------------------------------------------- checks
def _culprits(error_path: str, values: Mapping[str, Any]) -> list[str]:
    """The spec paths among ``values`` that an error at ``error_path`` is about."""
    try:
        where = ScenarioPath.parse(error_path)
    except ScenarioPathError:
        return []
    return [path for path in values if ScenarioPath.parse(path).overlaps(where)]


def _validate(
    data: Mapping[str, Any], values: Mapping[str, Any], keys: Mapping[str, str], label: str
) -> Scenario:
    """Validate the base with ``values`` set; an error names the spec key it comes from."""
    from rled_control.scenario import Scenario

    changed = dict(data)
    try:
        for path, value in values.items():
            changed = set_path(changed, ScenarioPath.parse(path), value)
        return Scenario.from_dict(changed)
    except ScenarioPathError as error:
        raise SweepSpecError(keys[error.path], f"on base {label!r}: {error}") from None
    except ConfigError as error:
        culprits = _culprits(error.path, values) or list(values)
        where = keys[culprits[0]] if len(culprits) == 1 else "grid"
        shown = ", ".join(f"{path} = {values[path]!r}" for path in culprits)
        raise SweepSpecError(where, f"{shown} on base {label!r}: {error}") from None


def _check_paths(spec: SweepSpec, bases: Sequence[_LoadedBase]) -> None:
    """Refuse paths on named fields; validate every grid point (and each random extreme).

    With an error axis, every grid point of a scenario base must have a controller whose
    estimates the axis redraws (:func:`~rled_control.sweep.recipe.redrawn_controllers`).
    """
    named = [
        name
        for name in ("kinematic_error", "actuator_error", "targets", "mode", "seeds", "controllers")
        if getattr(spec, name) is not None
    ]
    keys = {path: f"overrides[{path!r}]" for path in spec.overrides}
    keys.update({path: f"grid[{path!r}]" for path in spec.grid})
    keys["simulation.mode"] = "mode"
    extremes = []
    if spec.random is not None:
        keys.update({path: f"random.axes[{path!r}]" for path in spec.random.axes})
        extremes = [(p, v) for p, law in spec.random.axes.items() for v in law.extremes()]
    for path, where in keys.items():
        clash = overlaps_named(ScenarioPath.parse(path), named) if where != "mode" else None
        if clash is not None:
            raise SweepSpecError(
                where, f"{path} is set by the {clash} axis (see rled_control.sweep.recipe)"
            )
    redraw = spec.kinematic_error is not None or spec.actuator_error is not None
    axis = "kinematic_error" if spec.kinematic_error is not None else "actuator_error"
    points = itertools.product(spec.mode or (None,), *spec.grid.values())
    for index, (mode, *point) in enumerate(points):
        values = {**spec.overrides, **dict(zip(spec.grid, point, strict=True))}
        if mode is not None:
            values["simulation.mode"] = mode
        variants = [values] + [{**values, path: value} for path, value in extremes if not index]
        for base in bases:
            for variant in variants:
                scenario = _validate(base.data, variant, keys, base.label)
                kind = scenario.controller.type
                if redraw and kind not in redrawn_controllers() and base.redraws:
                    shown = ", ".join(f"{path} = {value!r}" for path, value in variant.items())
                    raise SweepSpecError(
                        axis,
                        f"on base {base.label!r}{' with ' + shown if shown else ''}: "
                        f"{RedrawError(kind)}",
                    )


def _check_seeds(spec: SweepSpec, bases: Sequence[_LoadedBase]) -> None:
    if spec.seeds is None:
        return
    errors = (spec.kinematic_error or ()) + (spec.actuator_error or ())
    paths = list(spec.overrides) + list(spec.grid) + list(spec.random.axes if spec.random else ())
    noisy = any(
        (base.data.get("simulation") or {}).get("noise") is not None for base in bases
    ) or any(path.startswith("simulation.noise") for path in paths)
    if not any(level > 0.0 for level in errors) and not noisy:
        raise SweepSpecError(
            "seeds",
            "the seeds vary nothing: they draw the initial estimates (give kinematic_error or "
            "actuator_error levels above 0) and the measurement noise (simulation.noise)",
        )


def _load_plugins(spec: SweepSpec) -> None:
    """Import the spec's plug-ins here, before anything is checked against the registry."""
    from rled_control.config.plugins import PluginError, load_plugin

    for index, source in enumerate(spec.plugins):
        try:
            load_plugin(source)
        except PluginError as error:
            raise SweepSpecError(f"plugins[{index}]", str(error)) from None


def _check_controllers(spec: SweepSpec, bases: Sequence[_LoadedBase]) -> None:
    """Every controller of the axis is registered and derives from each base (its rule).

    Raises:
        SweepSpecError: ``controllers[i]`` names no registered type (the registered ones are
            listed), or its rule fails on a base (no ``from_spid``, or not an SP-ID base).
    """
    if spec.controllers is None:
        return
    from rled_control.config.registry import UnknownControllerError, controller_type
    from rled_control.scenario import Scenario, scenario_for

    for index, name in enumerate(spec.controllers):
        try:
            controller_type(name)
        except UnknownControllerError as error:
            raise SweepSpecError(f"controllers[{index}]", str(error)) from None
        for base in bases:
            try:
                scenario_for(Scenario.from_dict(base.data), name)
            except ConfigError as error:
                raise SweepSpecError(
                    f"controllers[{index}]", f"{name!r} on base {base.label!r}: {error}"
                ) from None


# ---------------------------------------------------------------------------- the plan
def plan_sweep(spec: SweepSpec) -> SweepPlan:
    """Every run of ``spec``, after checking the spec against its bases.

    Raises:
        SweepSpecError: a base cannot be loaded, a target has the wrong length, an axis path
            or value is invalid for a base (the error names the spec key and the scenario
            path), a path clashes with a named axis, or the seeds vary nothing.
    """
    _load_plugins(spec)
    bases = [_load_base(i, base, spec) for i, base in enumerate(spec.bases)]
    _check_paths(spec, bases)
    _check_seeds(spec, bases)
    _check_controllers(spec, bases)
    draws: list[tuple[int | None, Mapping[str, Any]]] = [(None, {})]
    if spec.random is not None:
        draws = list(enumerate(spec.random.draws()))
    grid_paths = list(spec.grid)
    points = list(
        itertools.product(
            spec.kinematic_error or (None,),
            spec.actuator_error or (None,),
            spec.mode or (None,),
            *(spec.grid[path] for path in grid_paths),
            spec.controllers or (None,),
        )
    )
    runs: list[PlannedRun] = []
    columns: dict[str, None] = {"base": None}
    for base in bases:
        for (target_index, target), point, (draw_index, draw), seed in itertools.product(
            enumerate(_targets(base, spec)), points, draws, spec.seed_levels or (None,)
        ):
            kinematic, actuator, mode, *grid_values, controller = point
            inputs = RunInputs(seed, kinematic, actuator, target, mode, controller)
            values = {**spec.overrides, **dict(zip(grid_paths, grid_values, strict=True))}
            overrides = tuple(sorted({**values, **draw}.items()))
            row: dict[str, Any] = {"base": base.label}
            if target is not None:
                row["target"] = target_index
                row.update(
                    {f"target_{a}": x for a, x in zip(base.arm.task_axes, target, strict=True)}
                )
            named = {
                "kinematic_error": kinematic,
                "actuator_error": actuator,
                "mode": mode,
                "controller": controller,
            }
            row.update({name: level for name, level in named.items() if level is not None})
            row.update({path: _cell(v) for path, v in zip(grid_paths, grid_values, strict=True)})
            if draw_index is not None:
                row["draw"] = draw_index
                row.update({path: _cell(v) for path, v in draw.items()})
            if seed is not None:
                row["seed"] = seed
            columns.update(dict.fromkeys(row))
            identity = run_id(
                base.label, base.recipe, inputs, overrides, spec.tolerance, spec.collisions
            )
            runs.append(
                PlannedRun(
                    run_id=identity,
                    index=len(runs),
                    base=base.label,
                    recipe=base.recipe,
                    inputs=inputs,
                    overrides=overrides,
                    columns=tuple(row.items()),
                    tolerance=spec.tolerance,
                    collisions=spec.collisions,
                    plugins=spec.plugins,
                )
            )
    axes = tuple(
        name
        for name in columns
        if name not in {"seed", "draw"}
        and not name.startswith("target_")
        and (spec.random is None or name not in spec.random.axes)
        and len({json.dumps(dict(run.columns).get(name)) for run in runs}) > 1
    )
    first = [
        name for name in ("base", "target", "target_x", "target_y", "target_z") if name in columns
    ]
    ordered = tuple(first + [name for name in columns if name not in first])
    return SweepPlan(spec=spec, runs=tuple(runs), input_columns=ordered, axes=axes)
