"""Saturated functions s(e) = dS/de: the properties the paper lists before its eq. (16)."""

from __future__ import annotations

import numpy as np
import pytest

from rled_control.controllers.parts.saturation import (
    SATURATIONS,
    LinearSaturation,
    SaturationFunction,
    Tanh,
    UnknownSaturationError,
    get_saturation,
)
from rled_control.errors import InvalidParameterError

FUNCTIONS: dict[str, SaturationFunction] = {
    "tanh": Tanh(),
    "linear_saturation": LinearSaturation(gamma=0.1),
    "linear_saturation_sharp_knee": LinearSaturation(gamma=2.0, knee=0.9),
    "linear_saturation_soft_knee": LinearSaturation(gamma=0.05, knee=0.1),
}


def _grid(f: SaturationFunction) -> np.ndarray:
    """Seeded samples across the linear part, the knee and the saturated part (e ≠ 0)."""
    rng = np.random.default_rng(7)
    scale = 3.0 if not np.isfinite(f.threshold) else 3.0 * f.threshold
    e = np.concatenate((rng.uniform(-scale, scale, 400), np.linspace(-scale, scale, 401)))
    return e[e != 0.0]


@pytest.fixture(params=list(FUNCTIONS), ids=list(FUNCTIONS))
def f(request: pytest.FixtureRequest) -> SaturationFunction:
    return FUNCTIONS[request.param]


def test_potential_zero_at_origin_and_positive_elsewhere(f: SaturationFunction) -> None:
    """Property 1: S(0) = 0 and S(e) > 0 for e ≠ 0, also for large |e| (no overflow)."""
    assert f.S(0.0) == 0.0
    e = _grid(f)
    assert np.all(f.S(e) > 0.0)
    assert np.all(np.isfinite(f.S(np.array([-1e4, 1e4, -800.0, 800.0]))))


def test_s_is_the_derivative_of_the_potential(f: SaturationFunction) -> None:
    """S' = s, checked by central finite differences of S."""
    e = _grid(f)
    h = 1e-6 * (1.0 if not np.isfinite(f.threshold) else f.threshold)
    numeric = (f.S(e + h) - f.S(e - h)) / (2.0 * h)
    np.testing.assert_allclose(numeric, f.s(e), rtol=1e-6, atol=1e-8)


def test_s_prime_is_the_derivative_of_s(f: SaturationFunction) -> None:
    """s_prime = ds/de, checked by central finite differences of s (C¹ across the knee)."""
    e = _grid(f)
    h = 1e-7 * (1.0 if not np.isfinite(f.threshold) else f.threshold)
    numeric = (f.s(e + h) - f.s(e - h)) / (2.0 * h)
    np.testing.assert_allclose(numeric, f.s_prime(e), rtol=1e-5, atol=1e-6)
    s, s_prime = f.s_and_prime(e)
    np.testing.assert_array_equal(s, f.s(e))
    np.testing.assert_allclose(s_prime, f.s_prime(e), rtol=0, atol=1e-15)


def test_s_strictly_increasing_inside_and_saturated_outside(f: SaturationFunction) -> None:
    """Property 2: s strictly increasing for |e| < γ, odd, |s| ≤ bound, constant beyond γ."""
    limit = 5.0 if not np.isfinite(f.threshold) else f.threshold
    inside = np.linspace(-limit, limit, 2001)[1:-1]
    assert np.all(np.diff(f.s(inside)) > 0.0)
    assert np.all(f.s_prime(inside) > 0.0)
    e = _grid(f)
    np.testing.assert_allclose(f.s(-e), -f.s(e), rtol=0, atol=1e-15)
    assert np.all(np.abs(f.s(e)) <= f.bound)
    if np.isfinite(f.threshold):
        outside = np.linspace(f.threshold, 10.0 * f.threshold, 50)
        np.testing.assert_allclose(f.s(outside), f.bound, rtol=0, atol=1e-15)
        np.testing.assert_allclose(f.s(-outside), -f.bound, rtol=0, atol=1e-15)
        np.testing.assert_allclose(f.s_prime(outside), 0.0, atol=1e-15)
    else:
        np.testing.assert_allclose(f.s(np.array([40.0, -40.0])), [f.bound, -f.bound])


def test_potential_dominates_squared_s(f: SaturationFunction) -> None:
    """Property 3 (eq. 16): S(e) ≥ c s(e)² with the stated c > 0; c is tight near e = 0."""
    assert f.c > 0.0
    e = _grid(f)
    assert np.all(f.S(e) >= f.c * f.s(e) ** 2 * (1.0 - 1e-12))
    small = 1e-4 * (1.0 if not np.isfinite(f.threshold) else f.threshold)
    ratio = f.S(small) / f.s(small) ** 2
    assert ratio == pytest.approx(f.c, rel=1e-3)


def test_tanh_matches_its_closed_forms() -> None:
    """Tanh: s = tanh, S = ln cosh (overflow-free form agrees where cosh is finite)."""
    e = np.linspace(-20.0, 20.0, 81)
    np.testing.assert_allclose(Tanh().s(e), np.tanh(e))
    np.testing.assert_allclose(Tanh().S(e), np.log(np.cosh(e)), rtol=1e-12, atol=1e-15)


def test_registry_builds_each_function_from_its_description(f: SaturationFunction) -> None:
    """get_saturation(**to_dict()) rebuilds an equal function (the scenario round trip)."""
    description = f.to_dict()
    rebuilt = get_saturation(description.pop("name"), **description)
    assert rebuilt == f
    assert set(SATURATIONS) == {"tanh", "linear_saturation"}


def test_registry_errors_name_the_choices() -> None:
    """Unknown names list the valid names; unknown or bad parameters name the parameter."""
    with pytest.raises(
        UnknownSaturationError, match="Available: \\['tanh', 'linear_saturation'\\]"
    ):
        get_saturation("sigmoid")
    with pytest.raises(KeyError):
        get_saturation("sigmoid")
    with pytest.raises(InvalidParameterError, match="unknown \\['width'\\]"):
        get_saturation("linear_saturation", width=1.0)
    with pytest.raises(InvalidParameterError, match="gamma"):
        LinearSaturation(gamma=-1.0)
    with pytest.raises(InvalidParameterError, match="knee"):
        LinearSaturation(gamma=1.0, knee=1.0)
