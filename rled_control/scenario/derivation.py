"""A scenario for another controller: the same plant, start and estimates, its own gains.

:func:`scenario_for` turns an SP-ID scenario into one that names another registered controller
with the section that controller's rule derives (:attr:`ControllerType.from_spid
<rled_control.config.registry.ControllerType.from_spid>`): the true arm, motors, damping,
joint limits, initial state, target, horizon and solver stay as they are, and so do the initial
estimates the controller shares with SP-ID. ``rled-control compare`` and
``scenario_from_arm(controller=...)`` use it; ``scenario.to_yaml()`` of the result is an ordinary
config for that controller.
"""

from __future__ import annotations

from rled_control.config.registry import controller_type, controller_types
from rled_control.errors import ConfigError
from rled_control.scenario.resolution import ResolvedScenario
from rled_control.scenario.schema import Scenario

__all__ = ["scenario_for"]


def scenario_for(scenario: Scenario | ResolvedScenario, controller: str) -> Scenario:
    """The scenario with ``controller`` in place of its SP-ID controller (module docstring).

    A scenario that already names ``controller`` is returned as it is.

    Args:
        scenario: an SP-ID scenario (resolved here when it is not).
        controller: a registered controller type.

    Raises:
        UnknownControllerError: no such type (lists the registered ones).
        ConfigError: the type has no rule from SP-ID, or the scenario's controller is not
            SP-ID (the baselines' gains are derived from SP-ID's).
    """
    entry = controller_type(controller)
    base = scenario.scenario if isinstance(scenario, ResolvedScenario) else scenario
    if base.controller.type == controller:
        return base
    if entry.from_spid is None:
        derivable = [item.name for item in controller_types() if item.from_spid is not None]
        raise ConfigError(
            "controller.type",
            f"controller {controller!r} has no rule for its section from an SP-ID scenario; "
            f"types that have one: {derivable}",
        )
    resolved = scenario if isinstance(scenario, ResolvedScenario) else scenario.resolve()
    section = entry.from_spid(resolved)
    name = f"{base.name}_{controller}" if base.name else controller
    description = (
        f"{base.description or ''} Controller {controller!r}, its section derived from the "
        "SP-ID scenario's by the rule of rled_control.scenario."
        f"{entry.section.__module__.rsplit('.', 1)[-1]}."
    ).strip()
    return base.model_copy(update={"controller": section, "name": name, "description": description})
