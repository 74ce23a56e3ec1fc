"""The controller registry: which controllers a scenario can name, and how each is built.

A scenario names its controller, ``controller: {type: NAME, ...}``; the rest of that mapping is
the controller's own section. A controller's package defines a :class:`ControllerType` in its
``config.py``, and :func:`register_controller` adds it: the built-in ones are registered in one
place, :mod:`rled_control.controllers` (loaded on the first look-up), and a controller outside
the package registers the same way:

.. code-block:: python

    SPID = ControllerType(
        name="spid",
        summary="SP-ID, Liu & Poignet eqs. 9-15 and 36-40",
        section=SPIDConfig,  # a ControllerConfig with type: Literal["spid"]
        resolve=resolve_spid,  # (section, ResolutionContext) -> settings
        build=build_spid,  # (settings, ControllerInputs) -> Controller
        compared=True,  # in ``rled-control compare``'s default set
    )
    register_controller(SPID)

``resolve`` turns the validated section into the controller's typed settings, checking what
needs the arm (vector lengths, parameter names, bounds) and raising
:class:`~rled_control.errors.ConfigError` with the section's paths
(:class:`~rled_control.scenario.resolution.ResolutionContext` names them); ``build`` makes a
fresh controller from those settings and the :class:`ControllerInputs`, which hold only what
a controller may see (the regressor's structure and the target) unless the type declares
``reads_true_model`` (an oracle baseline), which adds the true plant. ``from_spid``, when a
type has it, is its rule for its own section in an SP-ID scenario (the baselines' gains from
SP-ID's, for ``rled-control compare`` and ``Scenario.from_arm(controller=...)``). The other
declared attributes tell the commands what the type supports (``compared``,
``stability_result``, ``spid_estimates``), so no command names a controller.

Installed plug-ins register through the entry-point group ``rled_control.controllers``
(:mod:`rled_control.config.plugins`), loaded after the built-ins at the first look-up.

This module sits below both the controllers' ``config`` modules and :mod:`rled_control.scenario`;
it imports neither (the built-in list is imported by name, at the first look-up).
"""

from __future__ import annotations

import importlib
import types
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generic, Literal, TypeVar

import numpy as np

from rled_control.config.values import ConfigSection
from rled_control.errors import RLEDControlError, _MessageKeyError

if TYPE_CHECKING:
    from rled_control.controllers.base import Controller
    from rled_control.kinematics import KinematicRegressor
    from rled_control.plant.rled_plant import RLEDPlant
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = [
    "DEFAULT_CONTROLLER",
    "ControllerConfig",
    "ControllerInputs",
    "ControllerType",
    "UnknownControllerError",
    "controller_type",
    "compared_controllers",
    "controller_types",
    "register",
    "register_controller",
]

#: The controller of a scenario that names none (and of the old top-level form).
DEFAULT_CONTROLLER = "spid"


class ControllerConfig(ConfigSection):
    """Base of a controller's section, ``controller: {type: NAME, ...}``.

    A subclass narrows ``type`` to its registered name (``type: Literal["spid"] = "spid"``)
    and adds the controller's own keys (gains, estimates, ...).

    Attributes:
        type: the registered name of the controller.
    """

    type: str


@dataclass(frozen=True)
class ControllerInputs:
    """What a controller is built from: the resolved scenario's objects it may see.

    Attributes:
        regressor: the kinematic regressor (the chain's structure; never the true θ_J).
        target: the task-space set point X_d (m,). [m]
        plant: the true plant (arm, motors, damping), given only to a type that declares
            ``reads_true_model``; ``None`` otherwise.
    """

    regressor: KinematicRegressor
    target: np.ndarray
    plant: RLEDPlant | None = None


SectionT = TypeVar("SectionT", bound=ControllerConfig)
SettingsT = TypeVar("SettingsT")


@dataclass(frozen=True)
class ControllerType(Generic[SectionT, SettingsT]):
    """A controller a scenario can name.

    Attributes:
        name: its name in ``controller: {type: NAME}`` and in the run record.
        summary: one line saying what it is (and where its law comes from).
        section: its config section (a :class:`ControllerConfig` whose ``type`` is ``name``).
        resolve: ``(section, context) -> settings``: the section checked against the arm and
            turned into the controller's typed settings (raises ConfigError with paths).
        build: ``(settings, inputs) -> Controller``: a fresh controller at its initial state.
        reads_true_model: whether ``build`` is given the true plant (an oracle); every other
            controller sees only the regressor and the target.
        from_spid: the type's documented rule for its section in a scenario whose controller
            is SP-ID (``resolved -> section``: same plant, start, target and initial
            estimates, its own gains from SP-ID's); what ``rled-control compare`` runs.
            ``None``: the type has no such rule.
        compared: whether ``rled-control compare`` (and :func:`rled_control.compare`) runs it
            by default (in registration order); a compared type other than the scenario's
            own needs ``from_spid``.
        stability_result: which of the paper's results the sufficient conditions that
            ``rled-control check`` evaluates come from for this type's gains: ``"theorem"``
            (the whole closed loop, SP-ID's voltage law) or ``"lemma"`` (step 1 alone, with
            I = I_d: what a cascade's current loop does not guarantee).
        spid_estimates: whether its section holds SP-ID's ``estimates`` and ``bounds`` keys
            (θ̂_J, K̂_N, K̂'_N, ...), so a sweep's error axes can redraw them.
    """

    name: str
    summary: str
    section: type[SectionT]
    resolve: Callable[[SectionT, ResolutionContext], SettingsT]
    build: Callable[[SettingsT, ControllerInputs], Controller]
    reads_true_model: bool = False
    from_spid: Callable[[ResolvedScenario], SectionT] | None = None
    compared: bool = False
    stability_result: Literal["theorem", "lemma"] = "lemma"
    spid_estimates: bool = False


class UnknownControllerError(RLEDControlError, _MessageKeyError):
    """No controller of that name is registered; lists the registered ones."""

    def __init__(self, name: str, available: tuple[str, ...]) -> None:
        self.name = name
        self.available = available
        super().__init__(f"unknown controller type {name!r}; registered types: {list(available)}")


_REGISTRY: dict[str, ControllerType[Any, Any]] = {}
#: The module whose import registers the built-in controllers (above this one: imported by
#: name, on the first look-up or registration, so that this module imports no controller).
BUILTIN_MODULE = "rled_control.controllers"


def _load_builtins() -> None:
    """Import :data:`BUILTIN_MODULE` (once; a no-op while it is being imported)."""
    importlib.import_module(BUILTIN_MODULE)


#: Whether the entry points of installed plug-ins are loaded: ``"pending"``, ``"loading"``
#: (while they import: their own registrations must not load them again) or ``"done"``.
_entry_points = "pending"


def _load_all() -> None:
    """The built-in controllers, then (once per process) the installed plug-ins' entry points.

    An entry point's value is a module whose import registers its controllers, or a
    :class:`ControllerType`, registered here
    (:data:`rled_control.config.plugins.ENTRY_POINT_GROUP`). A broken entry point raises
    :class:`~rled_control.config.plugins.PluginError` naming it, at every look-up until it
    is fixed (it is never skipped silently).
    """
    global _entry_points
    _load_builtins()
    if _entry_points != "pending":
        return
    from rled_control.config.plugins import PluginError, entry_point_values

    _entry_points = "loading"
    try:
        for shown, value in entry_point_values():
            if isinstance(value, ControllerType):
                register_controller(value)
            elif not isinstance(value, types.ModuleType):
                raise PluginError(
                    shown, f"names a {type(value).__name__}: give a module or a ControllerType"
                )
    except BaseException:
        _entry_points = "pending"
        raise
    _entry_points = "done"


def register_controller(
    entry: ControllerType[SectionT, SettingsT],
) -> ControllerType[SectionT, SettingsT]:
    """Add a controller type to the registry (once per name); return it.

    The built-in types are registered first (by :mod:`rled_control.controllers`), so a
    controller registered from outside the package comes after them in
    :func:`controller_types`.

    Raises:
        ValueError: the name is registered already by another entry, or the section's
            ``type`` does not default to the name.
    """
    field = entry.section.model_fields.get("type")
    if field is None or field.default != entry.name:
        raise ValueError(
            f"controller section {entry.section.__name__} must declare "
            f"type: Literal[{entry.name!r}] = {entry.name!r}"
        )
    _load_builtins()
    known = _REGISTRY.get(entry.name)
    if known is not None and known != entry:
        raise ValueError(f"a controller type {entry.name!r} is registered already")
    _REGISTRY[entry.name] = entry
    return entry


def controller_type(name: str) -> ControllerType[Any, Any]:
    """The registered controller type ``name``.

    Raises:
        UnknownControllerError: no such type (a ``KeyError``; lists the registered ones).
        PluginError: an installed plug-in's entry point fails to load.
    """
    _load_all()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownControllerError(name, tuple(_REGISTRY)) from None


def controller_types() -> tuple[ControllerType[Any, Any], ...]:
    """Every registered controller type, in registration order (plug-ins' after the built-ins).

    Raises:
        PluginError: an installed plug-in's entry point fails to load.
    """
    _load_all()
    return tuple(_REGISTRY.values())


def compared_controllers() -> tuple[str, ...]:
    """The names of the types ``compare`` runs by default (``compared``), in registration order."""
    return tuple(entry.name for entry in controller_types() if entry.compared)


#: The name the registry's first releases used for :func:`register_controller`.
register = register_controller
