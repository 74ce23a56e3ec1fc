"""The ``initial_state`` section of a scenario: q(0) given, or solved from a task position X(0).

Structure only (one of ``q0`` or ``X0``; the IK choices only with ``X0``); the inverse
kinematics runs on the true model when the scenario is resolved
(:mod:`rled_control.scenario.resolution`).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import field_validator, model_validator

from rled_control.config.values import ConfigSection, Vector, config_value_error

__all__ = ["IKBranch", "InitialStateConfig"]


class IKBranch(ConfigSection):
    """Chooses an inverse-kinematics solution by the sign of one joint.

    Attributes:
        joint: URDF name of a moving joint.
        sign: ``positive`` (q > 0) or ``negative`` (q < 0); angles are wrapped to (−π, π]
            first for joints without finite limits.
    """

    joint: str
    sign: Literal["positive", "negative"]


class InitialStateConfig(ConfigSection):
    """The initial joint position: given, or from inverse kinematics of a task position.

    The joint velocities, currents and controller states start at zero.

    Attributes:
        q0: joint positions.  # [rad] or [m]
        X0: task position; q0 is then solved on the true model.  # [m]
        ik_branch: one or several joint-sign constraints choosing the IK solution.
        ik_seed: joint positions to start the IK from (the solution nearest it wins).
    """

    q0: Vector | None = None
    X0: Vector | None = None
    ik_branch: tuple[IKBranch, ...] | None = None
    ik_seed: Vector | None = None

    @field_validator("ik_branch", mode="before")
    @classmethod
    def _branch_list(cls, value: Any) -> Any:
        return [value] if isinstance(value, dict) else value

    @model_validator(mode="after")
    def _one_of(self) -> InitialStateConfig:
        if (self.q0 is None) == (self.X0 is None):
            raise config_value_error(
                "initial_state", "give exactly one of 'q0' (joints) or 'X0' (task position)"
            )
        if self.q0 is not None and (self.ik_branch is not None or self.ik_seed is not None):
            raise config_value_error(
                "initial_state", "'ik_branch' and 'ik_seed' only apply with 'X0', not 'q0'"
            )
        return self
