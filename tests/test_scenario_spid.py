"""The SP-ID scenario section agrees with the domain objects it describes.

The gains section has exactly SPIDGains' fields; the estimate symbol table maps every YAML key
onto a field of SPIDEstimates and an estimate the controller records; typed objects written as
sections read back to the same values.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rled_control.controllers.parts.saturation import LinearSaturation, get_saturation
from rled_control.controllers.spid.config import (
    ESTIMATE_SYMBOLS,
    PER_PARAMETER_GAINS,
    BoundsConfig,
    EstimatesConfig,
    GainsConfig,
    SaturationConfig,
)
from rled_control.controllers.spid.law import SPIDBounds, SPIDEstimates, SPIDGains
from rled_control.scenario.schema import ACTUATOR_FIELDS, ActuatorsConfig
from tests import spid_setup as paper


def test_gains_section_has_exactly_the_fields_of_spid_gains() -> None:
    """Every SPIDGains field is a key of the gains section and nothing else is.

    A gain added to SPIDGains without its key here (or the reverse) fails this test; so does
    a gain that is a scalar in one and a vector in the other.
    """
    domain = [f.name for f in dataclasses.fields(SPIDGains)]
    assert list(GainsConfig.model_fields) == domain
    scalars = {name for name, f in GainsConfig.model_fields.items() if f.annotation is float}
    assert scalars == {"k_p", "alpha"}
    with pytest.raises(ValueError, match="must be a scalar"):
        SPIDGains(**{**paper.GAINS, "k_p": [1.0, 2.0]})  # type: ignore[arg-type]
    assert set(PER_PARAMETER_GAINS) <= set(domain)


@pytest.mark.parametrize("allow_zero", [False, True])
def test_gains_written_as_a_section_read_back_equal(allow_zero: bool) -> None:
    """SPIDGains → GainsConfig → SPIDGains keeps every value, the flag included."""
    gains = SPIDGains(
        **{
            **paper.GAINS,
            "K_v": np.array([900.0, 1100.0]),
            "L_1": np.array([1.0, 2.0, 3.0]),
            "K_I": 0.0 if allow_zero else 260.0,
            "allow_zero_integral": allow_zero,
        }
    )
    again = GainsConfig.from_gains(gains).to_gains()
    for f in dataclasses.fields(SPIDGains):
        np.testing.assert_array_equal(getattr(again, f.name), getattr(gains, f.name), f.name)


def test_estimate_symbol_table_covers_the_estimates_and_the_record() -> None:
    """Each YAML estimate key maps to one SPIDEstimates field and one recorded estimate.

    The table is a bijection between the section's keys, SPIDEstimates' fields and the names
    the controller describes (its state's blocks); the actuator table maps onto Actuators.
    """
    assert set(ESTIMATE_SYMBOLS) == set(EstimatesConfig.model_fields)
    fields = [f.name for f in dataclasses.fields(SPIDEstimates)]
    assert sorted(ESTIMATE_SYMBOLS.values()) == sorted(fields)
    recorded = [info.name for info in paper.controller(1).estimate_info]
    assert sorted(recorded) == sorted(fields)
    blocks = paper.controller(1).unpack_state(paper.controller(1).initial_state())._fields
    assert set(fields) <= set(blocks)
    optional = {"voltage_limit", "rated_current"}
    assert set(ACTUATOR_FIELDS) | optional == set(ActuatorsConfig.model_fields)
    assert sorted(ACTUATOR_FIELDS.values()) == sorted(
        ["inductance", "resistance", "back_emf", "torque_constant"]
    )


def test_estimates_bounds_and_saturation_written_as_sections_read_back() -> None:
    """SPIDEstimates, SPIDBounds and a saturation function written as sections read back."""
    names = paper.regressor().names
    estimates = paper.estimates(2)
    section = EstimatesConfig.from_estimates(estimates, names)
    assert list(section.theta_J) == list(names)  # by name
    for key, symbol in ESTIMATE_SYMBOLS.items():
        value = getattr(section, key)
        got = [value[n] for n in names] if key == "theta_J" else value
        np.testing.assert_array_equal(
            np.broadcast_to(got, getattr(estimates, symbol).shape), getattr(estimates, symbol)
        )
    bounds = SPIDBounds([0.1, 0.1, -0.5], [1.0, 1.2, 0.5], theta_K_min=0.02)
    written = BoundsConfig.from_bounds(bounds, names)
    assert [written.theta_J_max[n] for n in names] == bounds.theta_J_max.tolist()
    assert written.theta_K_min == 0.02
    function = LinearSaturation(gamma=0.03, knee=0.5)
    saturation = SaturationConfig.from_function(function)
    assert get_saturation(saturation.name, **saturation.params) == function
