"""Seeded random draws of scenario fields: the ``random`` section of a sweep spec."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from rled_control.sweep.fields import SpecSection, parse_path, plain, unique


class Distribution(SpecSection):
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
            unique(self.choice, "choice")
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
        return plain(choices[int(rng.integers(len(choices)))])

    def extremes(self) -> tuple[Any, ...]:
        """The values that bound the draws (the ends of a range, or every choice)."""
        bounds = self.uniform or self.log_uniform or self.integers
        return tuple(bounds) if bounds is not None else tuple(plain(self.choice or ()))


class RandomSampling(SpecSection):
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
            parse_path(path)
        return axes

    def draws(self) -> tuple[dict[str, Any], ...]:
        """The drawn values, one ``{path: value}`` per draw."""
        draws = []
        for index in range(self.count):
            rng = np.random.default_rng([self.seed, index])
            draws.append({path: law.draw(rng) for path, law in self.axes.items()})
        return tuple(draws)
