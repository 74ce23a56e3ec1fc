r"""Your own controller in a scenario: its section, resolution, rule from SP-ID and type.

The scenario side of :class:`~rled_control.controllers.cascade_base.CascadeController`. A
controller of that shape declares only its gains; the rest of its section is this module's:

.. code-block:: yaml

    controller:
      type: task_space_pd                  # the registered name
      gains: {K_p: 300.0, K_d: 80.0}        # the law's own gains (its gains section)
      current_loop: {bandwidth: 125.0}      # ω_c of the PI loop [1/s]
      estimates: {theta_J: {joint2.x: 0.5, ...}, K_N_hat: [15.0, 12.0],
                  L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0]}
      saturation: {name: tanh}              # s(e), tanh by default

A gains section is a :class:`~rled_control.config.values.ConfigSection` whose fields say what
each gain has one entry per: :data:`JointGain` (a number for every joint, or one per joint:
the law gets an (n,) array), :data:`TaskGain` (per task axis: (m,)), or any other value type
of :mod:`rled_control.config.values` (``PositiveReal``, ...: the law gets it as given).
Lengths are checked against the arm with errors naming the path
(``controller.gains.K_d: expected 2 values (one per joint [...]), got 3``).

:func:`cascade_controller_type` makes the
:class:`~rled_control.config.registry.ControllerType` (generic ``resolve`` and ``build``);
with ``gains_from_spid`` it also has the rule ``rled-control compare`` and the sweeps'
``controllers`` axis use on an SP-ID scenario: the same initial θ̂_J, K̂_N, L̂, R̂, K̂_E and
saturation as SP-ID, the PI loop at SP-ID's current-loop bandwidth ω_c = (R̂ + K_D)/L̂
(:func:`~rled_control.controllers.current_loop_config.current_loop_from_spid`), and the law's
gains from SP-ID's by the function you give.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any

import numpy as np
from pydantic import Field

from rled_control.config.registry import ControllerConfig, ControllerInputs, ControllerType
from rled_control.config.values import ConfigSection, PositiveVector
from rled_control.controllers.adaptive_jacobian_cascade.config import (
    CascadeEstimatesConfig,
    cascade_estimates_from_spid,
)
from rled_control.controllers.cascade_base import CascadeController
from rled_control.controllers.current_loop_config import (
    CurrentLoopConfig,
    current_loop_from_spid,
    resolve_current_loop,
)
from rled_control.controllers.parts.current_loop import PICurrentLoop
from rled_control.controllers.parts.saturation import SaturationFunction
from rled_control.controllers.spid.config import SaturationConfig, resolve_saturation, spid_parts
from rled_control.controllers.spid.law import SPIDGains
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = [
    "CascadeSection",
    "CascadeSettings",
    "JointGain",
    "TaskGain",
    "cascade_controller_type",
]


@dataclass(frozen=True)
class _Entries:
    """What a gain has one entry per (the metadata of :data:`JointGain`, :data:`TaskGain`)."""

    per: str


#: A positive gain, a number for every joint or one per joint: the law gets (n,).
JointGain = Annotated[PositiveVector, _Entries("joint")]
#: A positive gain, a number for every task axis or one per axis: the law gets (m,).
TaskGain = Annotated[PositiveVector, _Entries("task_axis")]


class CascadeSection(ControllerConfig):
    """The section of a :class:`CascadeController`: its gains, the loop, estimates, s(e).

    A subclass narrows ``type`` to its name and ``gains`` to its gains section::

        class TaskSpacePDConfig(CascadeSection):
            type: Literal["task_space_pd"] = "task_space_pd"
            gains: TaskSpacePDGains

    Attributes:
        type: the registered name.
        gains: the law's gains (a subclass's own section).
        current_loop: the PI loop's bandwidth ω_c.
        estimates: θ̂_J, K̂_N (``K_N_hat``) and the loop's L̂, R̂, K̂_E.
        saturation: s(e) (tanh by default).
    """

    gains: ConfigSection
    current_loop: CurrentLoopConfig
    estimates: CascadeEstimatesConfig
    saturation: SaturationConfig = Field(default_factory=SaturationConfig)


@dataclass(frozen=True, eq=False)
class CascadeSettings:
    """A :class:`CascadeSection` checked against the arm: the constructor's arguments.

    Attributes:
        gains: the law's gains by name (per-joint ones (n,), per-axis ones (m,)).
        theta_J: θ̂_J (l,). [m]
        theta_K: K̂_N's diagonal (n,). [N·m/A]
        current_loop: the tuned PI loop.
        saturation: s(e).
    """

    gains: Mapping[str, Any]
    theta_J: np.ndarray
    theta_K: np.ndarray
    current_loop: PICurrentLoop
    saturation: SaturationFunction


def _resolve_gains(section: ConfigSection, context: ResolutionContext) -> dict[str, Any]:
    arm = context.arm
    values: dict[str, Any] = {}
    for name, field in type(section).model_fields.items():
        value = getattr(section, name)
        per = next((item.per for item in field.metadata if isinstance(item, _Entries)), None)
        path = f"gains.{name}"
        if per == "joint":
            values[name] = context.joint_vector(path, value)
        elif per == "task_axis":
            values[name] = context.vector(
                path, value, arm.m, f"one per task axis '{arm.task_axes}'"
            )
        else:
            values[name] = np.array(value, dtype=float) if isinstance(value, tuple) else value
    return values


def _config_value(value: Any) -> Any:
    """A number or an array as a config writes it (one number when all entries are equal)."""
    if isinstance(value, np.ndarray | list | tuple):
        listed = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
        return listed[0] if len(set(listed)) == 1 else listed
    if isinstance(value, np.generic):
        return value.item()
    return value


def cascade_controller_type(
    section: type[CascadeSection],
    law: type[CascadeController],
    *,
    summary: str,
    gains_from_spid: Callable[[SPIDGains], Mapping[str, Any]] | None = None,
    compared: bool = False,
) -> ControllerType[Any, CascadeSettings]:
    """The registry entry of a :class:`CascadeController` and its section.

    Args:
        section: its :class:`CascadeSection` subclass (``type`` defaults to the name).
        law: its :class:`CascadeController` subclass (``law.name`` is the registered name).
        summary: one line saying what it is and where its law comes from.
        gains_from_spid: its rule for its gains from SP-ID's (``SPIDGains`` → {gain: value});
            with it the type can join ``compare`` and a sweep's ``controllers`` axis.
        compared: whether ``compare`` runs it by default (needs ``gains_from_spid``).

    Returns:
        The :class:`ControllerType`; pass it to :func:`rled_control.register_controller`.

    Raises:
        InvalidParameterError: ``law.name`` is not the section's ``type``, or ``compared``
            without ``gains_from_spid``.
    """
    name = law.name
    declared = section.model_fields["type"].default
    if not name or declared != name:
        raise InvalidParameterError(
            "law.name", name, f"must be the section's type ({declared!r}): the registered name"
        )
    if compared and gains_from_spid is None:
        raise InvalidParameterError(
            "compared", compared, "compare derives the controller from SP-ID: give gains_from_spid"
        )
    gains_section = section.model_fields["gains"].annotation

    def build(settings: CascadeSettings, inputs: ControllerInputs) -> CascadeController:
        return law(
            inputs.regressor,
            inputs.target,
            settings.gains,
            settings.theta_J,
            settings.theta_K,
            settings.current_loop,
            saturation=settings.saturation,
        )

    def resolve(config: CascadeSection, context: ResolutionContext) -> CascadeSettings:
        estimates = config.estimates
        settings = CascadeSettings(
            gains=_resolve_gains(config.gains, context),
            theta_J=context.parameters("estimates.theta_J", estimates.theta_J),
            theta_K=context.joint_vector("estimates.K_N_hat", estimates.K_N_hat),
            current_loop=resolve_current_loop(config.current_loop, estimates, context),
            saturation=resolve_saturation(config.saturation, context),
        )
        try:
            build(settings, context.inputs())  # the law's own checks
        except (InvalidParameterError, ValueError) as error:
            raise context.fail("", f"{name}: {error}") from None
        return settings

    from_spid = None
    if gains_from_spid is not None:
        rule = gains_from_spid

        def from_spid(resolved: ResolvedScenario) -> CascadeSection:
            spid, settings = spid_parts(resolved)
            gains = {key: _config_value(value) for key, value in rule(settings.gains).items()}
            validated = (
                gains_section.model_validate(gains)
                if isinstance(gains_section, type) and issubclass(gains_section, ConfigSection)
                else gains
            )
            return section.model_validate(
                {
                    "gains": validated,
                    "current_loop": current_loop_from_spid(settings),
                    "estimates": cascade_estimates_from_spid(resolved),
                    "saturation": spid.saturation,
                }
            )

    return ControllerType(
        name=name,
        summary=summary,
        section=section,
        resolve=resolve,
        build=build,
        from_spid=from_spid,
        compared=compared,
    )
