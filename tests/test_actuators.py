"""Actuators: validation, broadcasting, immutability and voltage clipping."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rled_control.errors import InvalidParameterError, RLEDControlError
from rled_control.plant.actuators import Actuators

# The paper's motors (section IV).
PAPER = {
    "inductance": [1.0, 1.0],
    "resistance": [15.0, 15.0],
    "back_emf": [10.0, 8.0],
    "torque_constant": [10.0, 8.0],
}
FIELDS = ("inductance", "resistance", "back_emf", "torque_constant")


@pytest.mark.parametrize("field", FIELDS)
@pytest.mark.parametrize(
    ("bad", "requirement"),
    [
        (0.0, "positive (> 0) and finite"),
        (-1.0, "positive (> 0) and finite"),
        (math.nan, "positive (> 0) and finite"),
        (math.inf, "positive (> 0) and finite"),
        ([1.0, -2.0], "positive (> 0) and finite"),
        ("abc", "positive number or a 1-D sequence"),
        ([[1.0, 2.0]], "scalar or a 1-D sequence"),
        ([], "must not be empty"),
    ],
)
def test_invalid_value_names_field_value_and_requirement(
    field: str, bad: object, requirement: str
) -> None:
    """A non-positive, non-finite, non-numeric or mis-shaped field raises, naming all three."""
    kwargs = dict(PAPER, **{field: bad})
    with pytest.raises(InvalidParameterError) as info:
        Actuators(**kwargs)
    message = str(info.value)
    assert message.startswith(f"invalid {field} = {bad!r}")
    assert requirement in message
    assert info.value.name == field
    assert isinstance(info.value, ValueError) and isinstance(info.value, RLEDControlError)


def test_length_mismatch_names_the_odd_field() -> None:
    """Sequences of different lengths raise, naming the field whose length is the odd one."""
    with pytest.raises(InvalidParameterError, match=r"invalid back_emf = \[10.0, 8.0, 6.0\]"):
        Actuators(**dict(PAPER, back_emf=[10.0, 8.0, 6.0]))


@pytest.mark.parametrize("bad", [0.0, -24.0, math.nan, [24.0, -1.0]])
def test_invalid_voltage_limit(bad: object) -> None:
    """voltage_limit must be positive and not NaN; the error names it."""
    with pytest.raises(InvalidParameterError, match="invalid voltage_limit"):
        Actuators(**PAPER, voltage_limit=bad)


def test_all_scalars_is_ambiguous() -> None:
    """With every field scalar the joint count is unknown: the error points to uniform()."""
    with pytest.raises(InvalidParameterError, match=r"Actuators\.uniform"):
        Actuators(1.0, 15.0, 10.0, 10.0)


def test_scalars_broadcast_to_sequence_length() -> None:
    """Scalar fields broadcast to the length of the sequence fields; uniform() does the same."""
    mixed = Actuators(1.0, 15.0, [10.0, 8.0], (10.0, 8.0), voltage_limit=24.0)
    assert mixed.n == 2
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(mixed, field), PAPER[field])
        assert getattr(mixed, field).dtype == np.float64
    np.testing.assert_array_equal(mixed.voltage_limit, [24.0, 24.0])
    uniform = Actuators.uniform(2, 1.0, 15.0, [10.0, 8.0], [10.0, 8.0], voltage_limit=24.0)
    assert uniform == mixed and hash(uniform) == hash(mixed)
    assert Actuators.uniform(3, 1.0, 2.0, 3.0, 4.0).n == 3


def test_uniform_validates_n_and_lengths() -> None:
    """uniform() rejects a non-positive n and sequences whose length is not n."""
    for bad_n in (0, -1, 2.5, True):
        with pytest.raises(InvalidParameterError, match="invalid n"):
            Actuators.uniform(bad_n, 1.0, 15.0, 10.0, 10.0)
    with pytest.raises(InvalidParameterError, match="invalid back_emf.*expected n = 3"):
        Actuators.uniform(3, 1.0, 15.0, [10.0, 8.0], 10.0)


def test_equality_distinguishes_values_and_limits() -> None:
    """Equal parameters compare equal; a different value or a missing limit does not."""
    base = Actuators(**PAPER)
    assert base == Actuators(**PAPER)
    assert base != Actuators(**dict(PAPER, resistance=[15.0, 14.0]))
    assert base != Actuators(**PAPER, voltage_limit=24.0)


def test_immutable_and_independent_of_inputs() -> None:
    """Fields cannot be reassigned or written, and later changes to the inputs do not leak in."""
    source = np.array([10.0, 8.0])
    actuators = Actuators(1.0, 15.0, source, source)
    source[0] = 99.0
    np.testing.assert_array_equal(actuators.back_emf, [10.0, 8.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        actuators.resistance = np.array([1.0, 1.0])
    with pytest.raises(ValueError, match="read-only"):
        actuators.inductance[0] = 2.0


def test_clip_voltage_saturates_elementwise() -> None:
    """clip_voltage keeps |u_k| ≤ limit_k, is the identity inside and ±limit_k outside."""
    rng = np.random.default_rng(3)
    limit = np.array([12.0, 24.0, math.inf])
    actuators = Actuators.uniform(3, 1.0, 2.0, 3.0, 4.0, voltage_limit=limit)
    for _ in range(100):
        u = rng.normal(scale=30.0, size=3)
        clipped = actuators.clip_voltage(u)
        assert np.all(np.abs(clipped) <= limit)
        inside = np.abs(u) <= limit
        np.testing.assert_array_equal(clipped[inside], u[inside])
        np.testing.assert_array_equal(clipped[~inside], np.sign(u[~inside]) * limit[~inside])


def test_clip_voltage_without_limit_is_identity_copy() -> None:
    """Without a limit, clip_voltage returns the same values in a new array."""
    actuators = Actuators(**PAPER)
    u = np.array([1e6, -1e6])
    clipped = actuators.clip_voltage(u)
    np.testing.assert_array_equal(clipped, u)
    assert clipped is not u


def test_clip_voltage_checks_shape() -> None:
    """A voltage vector of the wrong length raises, naming the expected shape."""
    actuators = Actuators(**PAPER, voltage_limit=24.0)
    with pytest.raises(InvalidParameterError, match=r"shape \(2,\)"):
        actuators.clip_voltage([1.0, 2.0, 3.0])
