"""SP-ID's gain list is declared once, by the fields of SPIDGains, and every other list follows.

The declaration (each field's :class:`~rled_control.controllers.spid.values.GainSpec`) drives
the gains' own checks, the sizes of the scenario's ``gains`` section and the step-1 subset;
a section whose keys drift from the declaration is refused when its module is imported.
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

from rled_control.config.values import ConfigSection, PositiveVector
from rled_control.controllers.desired_current import DesiredCurrentGains
from rled_control.controllers.spid import SPID_GAINS, GainSpec, SPIDGains, sections
from rled_control.errors import InvalidParameterError
from tests.test_spid import rig


def test_the_declared_list_is_the_dataclass_fields_and_the_yaml_keys() -> None:
    """SPID_GAINS, SPIDGains' fields and GainsConfig's keys are one list in one order."""
    names = tuple(spec.name for spec in SPID_GAINS)
    assert names == tuple(f.name for f in fields(SPIDGains))
    assert names == tuple(sections.GainsConfig.model_fields)


def test_step_one_gains_are_the_desired_current_gains() -> None:
    """The gains declared for step 1 (9)-(15) are exactly DesiredCurrentGains' fields."""
    step_one = {spec.name for spec in SPID_GAINS if spec.step == 1}
    assert step_one == {f.name for f in fields(DesiredCurrentGains)}


def test_section_sizes_follow_the_declaration() -> None:
    """The per-parameter and per-task-axis gains of the section are the declared ones."""
    assert sections.PER_PARAMETER_GAINS == ("L_1",)
    assert sections.PER_TASK_AXIS_GAINS == ("Gamma",)


def test_a_section_that_drifts_from_the_declaration_is_refused() -> None:
    """A gains section missing a declared gain (or naming another) raises, naming both lists."""

    class Drifted(ConfigSection):
        k_p: PositiveVector

    with pytest.raises(TypeError, match="Drifted keys .* differ from SPIDGains"):
        sections._same_fields(Drifted, SPIDGains)


@pytest.mark.parametrize(
    "spec", [spec for spec in SPID_GAINS if spec.entries != "flag"], ids=lambda spec: spec.name
)
def test_each_declared_gain_is_checked_by_its_declaration(spec: GainSpec) -> None:
    """A zero gain is refused unless its declaration allows zero (Γ; K_I with the flag)."""
    gains = rig("paper").gains
    name = spec.name
    values = {f.name: getattr(gains, f.name) for f in fields(SPIDGains)}
    zero = 0.0 if spec.entries == "scalar" else np.zeros_like(values[name])
    changed = {**values, name: zero}
    if spec.zero == "always":
        SPIDGains(**changed)
    elif spec.zero == "allow_zero_integral":
        with pytest.raises(InvalidParameterError, match=name):
            SPIDGains(**changed)
        SPIDGains(**{**changed, "allow_zero_integral": True})
    else:
        with pytest.raises(InvalidParameterError, match=name):
            SPIDGains(**changed)
