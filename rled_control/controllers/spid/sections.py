"""The sections of SP-ID's scenario config and their resolution, shared with the baselines.

``gains`` (:class:`GainsConfig`), ``estimates``, ``bounds``, ``saturation`` and
``limit_avoidance``, and the functions that check them against the arm
(:func:`resolve_gains`, :func:`resolve_saturation`, :func:`resolve_limit_avoidance`,
:func:`bounds_error`). The baselines' sections reuse them;
:mod:`rled_control.controllers.spid.config` puts them together as ``type: spid``. The YAML
keys and their code symbols are tabled there.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import Field, model_validator

from rled_control.config.values import (
    ConfigSection,
    NonNegativeVector,
    ParameterVector,
    PositiveReal,
    PositiveVector,
    Real,
    config_value_error,
    key_path,
)
from rled_control.controllers.parts.limit_avoidance import LimitAvoidance
from rled_control.controllers.parts.saturation import SaturationFunction, get_saturation
from rled_control.controllers.spid.law import (
    SPIDBounds,
    SPIDEstimates,
    SPIDGains,
)
from rled_control.controllers.spid.values import SPID_GAINS
from rled_control.errors import InvalidParameterError, OutsideBoundsError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext

__all__ = [
    "ESTIMATE_SYMBOLS",
    "PER_PARAMETER_GAINS",
    "PER_TASK_AXIS_GAINS",
    "BoundsConfig",
    "EstimatesConfig",
    "GainsConfig",
    "LimitAvoidanceConfig",
    "SaturationConfig",
    "bounds_error",
    "check_gains",
    "resolve_gains",
    "resolve_limit_avoidance",
    "resolve_saturation",
    "yaml_value",
]

#: YAML key of ``estimates`` → the estimate's one spelling in the code (SPIDEstimates, state,
#: result, summary, figures).
ESTIMATE_SYMBOLS: dict[str, str] = {
    "theta_J": "theta_J",
    "K_N_hat": "theta_K",
    "K_N_prime_hat": "theta_KN_prime",
    "L_hat": "theta_L",
    "R_hat": "theta_R",
    "K_E_hat": "theta_KE",
}
#: The gains with one value per kinematic parameter (the others: one per joint, or a scalar,
#: or one per task axis), as :class:`SPIDGains` declares them.
PER_PARAMETER_GAINS = tuple(spec.name for spec in SPID_GAINS if spec.entries == "parameter")
#: The gains with one value per task axis, as :class:`SPIDGains` declares them.
PER_TASK_AXIS_GAINS = tuple(spec.name for spec in SPID_GAINS if spec.entries == "task_axis")


class GainsConfig(ConfigSection):
    r"""SP-ID gains: the fields of :class:`~rled_control.controllers.spid.law.SPIDGains`.

    Each vector gain is a number (every joint, every parameter for ``L_1``, every task axis
    for ``Gamma``) or one value per joint (per parameter, per task axis). The paper's values
    for its robot are in ``configs/paper_case1.yaml``;
    :func:`rled_control.design.defaults.default_gains` scales gains for any arm (there are no
    defaults here, but for ``Gamma``: a gain has no arm-independent value; ``Gamma = 0``
    switches the extension off).

    Attributes:
        k_p: :math:`K_p = k_p I` (eq. 9).
        K_v: :math:`K_v` (eq. 9).
        K_I: :math:`K_I` (eq. 9); > 0 unless ``allow_zero_integral``.
        Lambda: :math:`\Lambda` (eq. 10).  # [1/s]
        alpha: :math:`\alpha` (eqs. 10-11).
        K_D: current feedback :math:`K_D` (eq. 36).  # [V/A]
        L_1: :math:`L_1`, one value per kinematic parameter (eq. 12).
        L_2: :math:`L_2` (eq. 13).
        L_L: :math:`L_L` (eq. 37).
        L_R: :math:`L_R` (eq. 38).
        L_E: :math:`L_E` (eq. 39).
        L_N: :math:`L_N` (eq. 40).
        allow_zero_integral: permit K_I = 0 (the integrator off; e.g. to show the gravity
            offset it removes); off by default, as the paper's proof needs K_I > 0.
        Gamma: :math:`\Gamma \succeq 0`, the weight of the composite kinematic term, an
            **extension of the paper's law** (:class:`~rled_control.controllers.spid.law.SPIDGains`,
            DESIGN.md section 5): a number for every task axis or one value ≥ 0 per task
            axis. 0 (the default, and the paper configs') is law (12) exactly.
    """

    k_p: PositiveReal
    K_v: PositiveVector
    K_I: NonNegativeVector
    Lambda: PositiveVector  # [1/s]
    alpha: PositiveReal
    K_D: PositiveVector  # [V/A]
    L_1: PositiveVector
    L_2: PositiveVector
    L_L: PositiveVector
    L_R: PositiveVector
    L_E: PositiveVector
    L_N: PositiveVector
    allow_zero_integral: bool = False
    Gamma: NonNegativeVector = 0.0

    @model_validator(mode="after")
    def _valid_gains(self) -> GainsConfig:
        check_gains(self.to_gains, self.allow_zero_integral)
        return self

    def to_gains(self) -> SPIDGains:
        """The :class:`SPIDGains` (vector gains as given: a number or one per entry)."""
        values = {f.name: getattr(self, f.name) for f in fields(SPIDGains)}
        for name, value in values.items():
            if isinstance(value, tuple):
                values[name] = np.array(value, dtype=float)
        return SPIDGains(**values)

    @classmethod
    def from_gains(cls, gains: SPIDGains) -> GainsConfig:
        """The section that gives ``gains`` (every field of SPIDGains, as numbers or lists)."""
        data = gains.to_dict()
        return cls(**{name: yaml_value(value) for name, value in data.items()})


def check_gains(build: Callable[[], object], allow_zero_integral: bool) -> None:
    """Build a gains section's gains; a rule they break becomes an error at ``gains.<name>``."""
    try:
        build()
    except InvalidParameterError as error:
        message = error.requirement
        if error.name == "K_I" and not allow_zero_integral:
            message += " (K_I = 0 switches the integrator off: allow_zero_integral: true)"
        raise config_value_error("gains", message, key_path(error.name)) from None


class EstimatesConfig(ConfigSection):
    r"""The controller's initial estimates (the YAML keys of :data:`ESTIMATE_SYMBOLS`).

    Attributes:
        theta_J: :math:`\hat\theta_J(0)`, kinematic parameters (eq. 12), a list in the
            regressor's order or ``{name: value}``.  # [m]
        L_hat: :math:`\hat L(0)` (eq. 37), code ``theta_L``.  # [H]
        R_hat: :math:`\hat R(0)` (eq. 38), code ``theta_R``.  # [Ω]
        K_E_hat: :math:`\hat K_E(0)` (eq. 39), code ``theta_KE``.  # [V·s/rad]
        K_N_hat: :math:`\hat\theta_K(0)`, diagonal of :math:`\hat K_N` in
            :math:`I_d` (eqs. 9, 13), code ``theta_K``.  # [N·m/A]
        K_N_prime_hat: :math:`\hat K'_N(0)` in the voltage law (eqs. 36, 40), code
            ``theta_KN_prime``; ``None`` means the same as ``K_N_hat`` (as in the
            paper).  # [N·m/A]
    """

    theta_J: ParameterVector  # [m]
    L_hat: PositiveVector  # [H]
    R_hat: PositiveVector  # [Ω]
    K_E_hat: PositiveVector  # [V·s/rad]
    K_N_hat: PositiveVector  # [N·m/A]
    K_N_prime_hat: PositiveVector | None = None  # [N·m/A]

    @classmethod
    def from_estimates(
        cls, estimates: SPIDEstimates, parameter_names: tuple[str, ...]
    ) -> EstimatesConfig:
        """The section that gives ``estimates`` (θ̂_J by parameter name)."""
        theta_J = dict(zip(parameter_names, estimates.theta_J.tolist(), strict=True))
        values: dict[str, Any] = {"theta_J": theta_J}
        for key, symbol in ESTIMATE_SYMBOLS.items():
            if key != "theta_J":
                values[key] = yaml_value(getattr(estimates, symbol).tolist())
        return cls(**values)


class BoundsConfig(ConfigSection):
    r"""Projection bounds (eqs. 14-15).

    Attributes:
        theta_J_min: lower bounds of :math:`\hat\theta_J`, list or mapping.  # [m]
        theta_J_max: upper bounds of :math:`\hat\theta_J`, list or mapping.  # [m]
        theta_K_min: lower bound of every :math:`\hat\theta_K` entry; the default 1e-3
            N·m/A (the paper's A7) only keeps :math:`\hat K_N` invertible.  # [N·m/A]
    """

    theta_J_min: ParameterVector  # [m]
    theta_J_max: ParameterVector  # [m]
    theta_K_min: PositiveReal = 1e-3  # [N·m/A]

    @classmethod
    def from_bounds(cls, bounds: SPIDBounds, parameter_names: tuple[str, ...]) -> BoundsConfig:
        """The section that gives ``bounds`` (by parameter name)."""
        return cls(
            theta_J_min=dict(zip(parameter_names, bounds.theta_J_min.tolist(), strict=True)),
            theta_J_max=dict(zip(parameter_names, bounds.theta_J_max.tolist(), strict=True)),
            theta_K_min=bounds.theta_K_min,
        )


class SaturationConfig(ConfigSection):
    """The saturated function s(e) of eqs. 9-13 (:mod:`~.controllers.parts.saturation`).

    The default, ``tanh``, is the paper reproduction's (DESIGN A6). It does not limit the
    joint-velocity reference: :mod:`rled_control.design.defaults` explains why an arm built from
    defaults uses ``linear_saturation`` instead (with tanh a 0.35 m error asked for
    8 rad/s, tens of A and kV).

    Attributes:
        name: registry name, e.g. ``"tanh"`` or ``"linear_saturation"``.
        params: the function's parameters (``gamma``, ...).
    """

    name: str = "tanh"
    params: dict[str, Real] = Field(default_factory=dict)

    @classmethod
    def from_function(cls, function: SaturationFunction) -> SaturationConfig:
        """The section that gives ``function``."""
        data = function.to_dict()
        name = data.pop("name")
        return cls(name=name, params=data)


class LimitAvoidanceConfig(ConfigSection):
    r"""Joint-limit avoidance, an **extension of the paper's law** (off unless given).

    The barrier :math:`\mathcal B(q)` of :mod:`rled_control.controllers.parts.limit_avoidance` acts
    in a zone of width :math:`\rho_j` inside each of the URDF's finite joint limits; its gradient
    joins
    :math:`\hat J^T s(e)` in (9)-(11) and (13). Joints without limits are unaffected (their
    entries are ignored).

    Attributes:
        width: ρ_j, the zone's width inside each limit; at most half the joint's
            range.  # [rad] or [m]
        strength: μ_j, the barrier gradient at the limit, in the units of Ĵᵀ s(e).
    """

    width: PositiveVector  # [rad] or [m]
    strength: NonNegativeVector


def yaml_value(value: Any) -> Any:
    """A gain or estimate as YAML writes it: a number stays a number, an array a list."""
    if isinstance(value, list):
        return [float(v) for v in value]
    return value


def resolve_gains(gains: ConfigSection, context: ResolutionContext) -> dict[str, Any]:
    """A gains section's values sized: a number or one per joint, ``L_1`` one per parameter.

    Scalars of the law (``k_p``, ``alpha``) and flags stay as they are; ``Gamma`` is one per
    task axis; the path of a wrong length is ``gains.<name>``.
    """
    names = tuple(context.regressor.names)
    per_parameter = f"one per kinematic parameter {list(names)}"
    sized: dict[str, Any] = {}
    for name, field in type(gains).model_fields.items():
        value = getattr(gains, name)
        if field.annotation in (float, bool):  # k_p, alpha, allow_zero_integral
            sized[name] = value
        elif name in PER_PARAMETER_GAINS:
            sized[name] = context.vector(f"gains.{name}", value, len(names), per_parameter)
        elif name in PER_TASK_AXIS_GAINS:
            axes = context.arm.task_axes
            sized[name] = context.vector(
                f"gains.{name}", value, len(axes), f"one per task axis {list(axes)}"
            )
        else:
            sized[name] = context.joint_vector(f"gains.{name}", value)
    return sized


def resolve_saturation(section: SaturationConfig, context: ResolutionContext) -> SaturationFunction:
    """The saturated function a ``saturation`` section names (errors at its path)."""
    try:
        return get_saturation(section.name, **section.params)
    except KeyError as error:
        raise context.fail("saturation.name", str(error).strip("\"'")) from None
    except (TypeError, ValueError) as error:
        raise context.fail("saturation.params", str(error)) from None


def resolve_limit_avoidance(
    section: LimitAvoidanceConfig | None, context: ResolutionContext
) -> LimitAvoidance | None:
    """The joint-limit barrier a ``limit_avoidance`` section describes, or ``None``."""
    if section is None:
        return None
    width = context.joint_vector("limit_avoidance.width", section.width)
    strength = context.joint_vector("limit_avoidance.strength", section.strength)
    joint_lower, joint_upper = context.arm.lower_limits, context.arm.upper_limits
    span = joint_upper - joint_lower
    # joints without finite limits: their zones are never entered, any width will do
    width = np.where(np.isfinite(span), width, np.minimum(width, 1.0))
    try:
        return LimitAvoidance(lower=joint_lower, upper=joint_upper, width=width, strength=strength)
    except InvalidParameterError as error:
        raise context.fail(f"limit_avoidance.{error.name}", error.requirement) from None


def bounds_error(error: OutsideBoundsError, section: Any, context: ResolutionContext) -> Exception:
    """The ConfigError naming the key of the entry an :class:`OutsideBoundsError` is about.

    ``section`` is a controller section with ``estimates`` (``theta_J``, ``K_N_hat``) and
    ``bounds`` (:class:`BoundsConfig`), as SP-ID's and the adaptive cascade's are.
    """
    names = tuple(context.regressor.names)
    i = error.index
    est, bounds = section.estimates, section.bounds
    if error.bound_name == "theta_K_min":
        path = "estimates.K_N_hat" + (f"[{i}]" if isinstance(est.K_N_hat, tuple) else "")
        return context.fail(
            path,
            f"initial estimate {error.entry_value:g} is below bounds.theta_K_min = {error.bound:g}",
        )
    name = names[i]
    if error.name == "theta_J":
        side = "min" if error.bound_name == "theta_J_min" else "max"
        field = bounds.theta_J_min if side == "min" else bounds.theta_J_max
        relation = "below" if side == "min" else "above"
        return context.fail(
            f"bounds.theta_J_{side}" + context.element(field, i, name),
            f"the bounds do not contain the initial estimate of {name!r}: "
            f"estimates.theta_J{context.element(est.theta_J, i, name)} = "
            f"{error.entry_value:g} is {relation} theta_J_{side} = {error.bound:g}",
        )
    return context.fail(
        "bounds.theta_J_min" + context.element(bounds.theta_J_min, i, name),
        f"lower bound {error.entry_value:g} is not below the upper bound {error.bound:g} of "
        f"parameter {name!r}",
    )


def _same_fields(section: type[ConfigSection], values: type) -> None:
    """Refuse a section whose keys are not the dataclass's fields (the list is declared once)."""
    keys, declared = tuple(section.model_fields), tuple(f.name for f in fields(values))
    if keys != declared:
        raise TypeError(
            f"{section.__name__} keys {keys} differ from {values.__name__}'s {declared}"
        )


_same_fields(GainsConfig, SPIDGains)
