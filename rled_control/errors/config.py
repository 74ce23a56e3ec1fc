"""Errors of values and configuration: a parameter, a bound, a sample count, a scenario key."""

from __future__ import annotations

import math
from typing import Any

from rled_control.errors.base import RLEDControlError

__all__ = [
    "ConfigError",
    "InvalidParameterError",
    "OutsideBoundsError",
    "SampleCountError",
]


class InvalidParameterError(RLEDControlError, ValueError):
    """A physical parameter, gain or estimate has the wrong sign, shape or value."""

    def __init__(self, name: str, value: Any, requirement: str) -> None:
        self.name = name
        self.value = value
        self.requirement = requirement
        super().__init__(f"invalid {name} = {value!r}: {requirement}")


class SampleCountError(InvalidParameterError):
    """A run's horizon and rate give more samples than a run can count (int64 counters).

    Its ``name`` is ``"horizon"``; the message gives the count, the bound and both ways to
    fit (see :func:`rled_control.integration.settings.check_sample_counts`).

    Attributes:
        horizon: the horizon [s].
        rate_name: the setting of the rate, ``"output_rate"`` or ``"sample_rate"``.
        rate: its value [Hz].
        samples: horizon × rate, the samples it would count.
        max_samples: the bound on a count.
        max_horizon: the longest horizon at this rate [s].
        max_rate: the highest rate at this horizon [Hz].
    """

    def __init__(
        self,
        *,
        horizon: float,
        rate_name: str,
        rate: float,
        samples: float,
        max_samples: int,
    ) -> None:
        self.horizon = horizon
        self.rate_name = rate_name
        self.rate = rate
        self.samples = samples
        self.max_samples = max_samples
        self.max_horizon = max_samples / rate
        self.max_rate = max_samples / horizon
        what = "output samples" if rate_name == "output_rate" else "controller samples"
        count = f"{samples:.3g}" if math.isfinite(samples) else "more than 1.8e+308 (an overflow)"
        super().__init__(
            "horizon",
            horizon,
            f"{horizon:g} s at {rate_name} {rate:g} Hz is {count} {what}; a run counts "
            f"at most 2^62 = {max_samples:.3g} samples (int64 counters): a horizon of at "
            f"most {self.max_horizon:.3g} s at this rate, or {rate_name} at most "
            f"{self.max_rate:.3g} Hz at this horizon",
        )


class OutsideBoundsError(InvalidParameterError):
    """One entry of a value lies outside a bound it must respect.

    Raised for an initial estimate outside its projection bounds (paper eqs. 14-15) and for a
    lower bound that is not below its upper bound. Besides the message it carries the entry,
    so a caller (the scenario layer) can name the offending config key.

    Attributes:
        name: the value (``theta_J``, ``theta_K``, ``theta_J_min``).
        index: the offending entry's index.
        entry: the offending entry's name (a kinematic parameter), or ``None``.
        entry_value: the entry's value.
        bound_name: the bound it violates (``theta_J_max``, ``theta_K_min``, ...).
        bound: that bound's value at the same entry.
    """

    def __init__(
        self,
        name: str,
        value: Any,
        requirement: str,
        *,
        index: int,
        entry: str | None,
        entry_value: float,
        bound_name: str,
        bound: float,
    ) -> None:
        self.index = index
        self.entry = entry
        self.entry_value = entry_value
        self.bound_name = bound_name
        self.bound = bound
        super().__init__(name, value, requirement)


class ConfigError(RLEDControlError, ValueError):
    """A scenario configuration is invalid; ``path`` names the offending key.

    Attributes:
        path: the offending key's path, e.g. ``controller.gains.K_v[1]``.
        message: what is wrong and what is valid (without the path and the source).
        source: the config file, or ``None``.
    """

    def __init__(self, path: str, message: str, source: str | None = None) -> None:
        self.path = path
        self.message = message
        self.source = source
        prefix = f"{source}: " if source else ""
        super().__init__(f"{prefix}{path}: {message}")
