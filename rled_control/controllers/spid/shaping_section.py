r"""SP-ID's ``velocity_shaping`` section: the metric-shaped velocity reference (an extension).

Absent (the default) is the paper's y. Given, step 1 adds α p_S to y
(:mod:`rled_control.controllers.parts.velocity_shaping`, where the equations are):

.. code-block:: yaml

    controller:
      type: spid
      ...
      velocity_shaping:
        nu: 1.0            # ν ∈ [0, 1]: the blend toward the damped task metric
        damping: 0.05      # λ ≥ 0 of (A + λ² I); > 0 when ν = 1
        scale: 0.42        # c > 0: the fixed scale of A, e.g. σ_max(Ĵ)² at the planned goal
        metric_gain: 10.0  # c_g ≥ 0: the joint-limit weight of Ĝ (the barrier's zones)
        speed_limit: 2.0   # ω̄ > 0 [rad/s], the governor's bound; null (default): none

ν = 0, metric_gain = 0 and speed_limit null give p_S = 0: the paper's y.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pydantic import Field

from rled_control.config.values import ConfigSection, NonNegativeReal, PositiveReal
from rled_control.controllers.parts.velocity_shaping import VelocityShaping
from rled_control.errors import InvalidParameterError

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext

__all__ = ["VelocityShapingConfig", "resolve_velocity_shaping"]


class VelocityShapingConfig(ConfigSection):
    """``velocity_shaping``: the metric-shaped velocity reference (module docstring).

    Attributes:
        nu: ν ∈ [0, 1].
        damping: λ ≥ 0.
        scale: c > 0.
        metric_gain: c_g ≥ 0.
        speed_limit: ω̄ > 0, or ``None`` for no governor.  # [rad/s]
    """

    nu: float = Field(ge=0.0, le=1.0)
    damping: NonNegativeReal = 0.0
    scale: PositiveReal
    metric_gain: NonNegativeReal = 0.0
    speed_limit: PositiveReal | None = None


def resolve_velocity_shaping(
    section: VelocityShapingConfig | None, context: ResolutionContext
) -> VelocityShaping | None:
    """The shaping a ``velocity_shaping`` section describes, or ``None`` without one.

    Raises:
        ConfigError: at ``velocity_shaping.<field>`` (e.g. damping 0 with nu = 1).
    """
    if section is None:
        return None
    try:
        return VelocityShaping(
            nu=section.nu,
            damping=section.damping,
            scale=section.scale,
            metric_gain=section.metric_gain,
            speed_limit=math.inf if section.speed_limit is None else section.speed_limit,
        )
    except InvalidParameterError as error:
        raise context.fail(f"velocity_shaping.{error.name}", error.requirement) from None
