r"""The oracle ``ta_pd`` in a scenario: its section, resolution, rule and registration.

``controller: {type: ta_pd, ...}``
(:class:`~rled_control.controllers.ta_pd.TakegakiArimotoPD`: Takegaki & Arimoto's
transposed-Jacobian PD with gravity compensation [18], with the **exact** J, g and K_N, then a
PI current loop). It is the one registered type that **reads the true model**
(``reads_true_model``): :class:`~rled_control.scenario.registry.ControllerInputs` gives it
the true plant.

.. code-block:: yaml

    controller:
      type: ta_pd
      gains: {K_p: 1800.0, K_d: 83.33}   # [N/m] per task axis, [N·m·s/rad] per joint
      current_loop: {bandwidth: [124.0, 124.8]}  # [1/s]
      estimates: {L_hat: 2.5, R_hat: [10.0, 12.0], K_E_hat: [15.0, 10.0]}
      saturation: {name: tanh}  # or null: the plain −Jᵀ K_p e

**Rule from an SP-ID scenario** (:func:`from_spid`). The oracle gets SP-ID's velocity
damping and a stiffness chosen by a standard PD criterion for it. Quasi-statically (v ≈ y/Λ)
SP-ID's step 1 damps the joints with :math:`D = K_v / \Lambda`; the oracle's damping is the
same, :math:`K_d = D`, so both ask the same of the current loop. Its stiffness is the largest
:math:`K_p` (one value for every task axis) for which every mode of its torque-level loop
linearised at the goal q* (the true inverse kinematics of X_d seeded at q(0); exact gravity
compensation, so :math:`M\delta\ddot q = -K_p J^T J \delta q - (K_d + B)\delta\dot q`) has a
damping ratio of at least :data:`ORACLE_DAMPING_RATIO` = 1/√2: as stiff as its damping allows
without ringing (the slowest mode is then as fast as that damping permits). The paper's gains
give :math:`K_d` = 83.3 N·m·s/rad and :math:`K_p` ≈ 1.8·10³ N/m. The saturated function is
SP-ID's; the PI loop is at SP-ID's current-loop bandwidth on the same L̂, R̂, K̂_E
(:func:`rled_control.scenario.current_loop.current_loop_from_spid`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from rled_control.controllers.current_loop import PICurrentLoop
from rled_control.controllers.ta_pd import TakegakiArimotoGains, TakegakiArimotoPD
from rled_control.errors import ConfigError, InvalidParameterError
from rled_control.ik import inverse_kinematics
from rled_control.saturation import SaturationFunction
from rled_control.scenario.current_loop import (
    ActuatorEstimatesConfig,
    CurrentLoopConfig,
    actuator_estimates_from_spid,
    current_loop_from_spid,
    joint_values,
    resolve_current_loop,
)
from rled_control.scenario.registry import (
    ControllerConfig,
    ControllerInputs,
    ControllerType,
    register,
)
from rled_control.scenario.spid import SaturationConfig, resolve_saturation, spid_parts
from rled_control.scenario.values import ConfigSection, PositiveVector

if TYPE_CHECKING:
    from rled_control.scenario.resolution import ResolutionContext, ResolvedScenario

__all__ = [
    "ORACLE_DAMPING_RATIO",
    "TA_PD",
    "TakegakiArimotoConfig",
    "TakegakiArimotoGainsConfig",
    "oracle_gains",
    "oracle_modes",
]

#: Least damping ratio of every mode of the oracle's linearised loop at the goal [-] (1/√2).
ORACLE_DAMPING_RATIO = 2.0**-0.5


class TakegakiArimotoGainsConfig(ConfigSection):
    """The PD gains of [18].

    Attributes:
        K_p: task stiffness, a number for every task axis or one per axis.  # [N/m]
        K_d: joint damping, a number for every joint or one per joint.  # [N·m·s/rad]
    """

    K_p: PositiveVector  # [N/m]
    K_d: PositiveVector  # [N·m·s/rad]


class TakegakiArimotoConfig(ControllerConfig):
    """``controller: {type: ta_pd, ...}`` (the oracle: it reads the true model).

    Attributes:
        type: ``"ta_pd"``.
        gains: K_p, K_d.
        current_loop: the PI loop's bandwidth.
        estimates: the loop's L̂, R̂, K̂_E.
        saturation: s(e) in place of e (tanh by default, SP-ID's), or ``None`` for the plain
            PD.
    """

    type: Literal["ta_pd"] = "ta_pd"
    gains: TakegakiArimotoGainsConfig
    current_loop: CurrentLoopConfig
    estimates: ActuatorEstimatesConfig
    saturation: SaturationConfig | None = SaturationConfig()


@dataclass(frozen=True, eq=False)
class TakegakiArimotoSettings:
    """The oracle's resolved settings.

    Attributes:
        gains: K_p (m,) and K_d (n,).
        current_loop: the tuned PI loop.
        saturation: s(e), or ``None`` (plain e).
    """

    gains: TakegakiArimotoGains
    current_loop: PICurrentLoop
    saturation: SaturationFunction | None


def build_ta_pd(settings: TakegakiArimotoSettings, inputs: ControllerInputs) -> TakegakiArimotoPD:
    """A fresh oracle, built from the true plant the registry gives it.

    Raises:
        InvalidParameterError: the inputs carry no plant (the type must read the true model).
    """
    if inputs.plant is None:
        raise InvalidParameterError(
            "inputs.plant", None, "ta_pd reads the true model: it needs the plant"
        )
    return TakegakiArimotoPD(
        inputs.plant,
        inputs.target,
        settings.gains,
        settings.current_loop,
        saturation=settings.saturation,
    )


def resolve_ta_pd(
    section: TakegakiArimotoConfig, context: ResolutionContext
) -> TakegakiArimotoSettings:
    """The section checked against the arm as :class:`TakegakiArimotoSettings`.

    Raises:
        ConfigError: a wrong length (``gains.K_p`` one per task axis, ``gains.K_d`` one per
            joint), an unknown saturation function.
    """
    arm = context.arm
    axes = f"one per task axis '{arm.task_axes}'"
    gains = TakegakiArimotoGains(
        K_p=context.vector("gains.K_p", section.gains.K_p, arm.m, axes),
        K_d=context.joint_vector("gains.K_d", section.gains.K_d),
    )
    settings = TakegakiArimotoSettings(
        gains=gains,
        current_loop=resolve_current_loop(section.current_loop, section.estimates, context),
        saturation=None
        if section.saturation is None
        else resolve_saturation(section.saturation, context),
    )
    try:
        build_ta_pd(settings, context.inputs())  # the controller's own checks
    except InvalidParameterError as error:
        raise context.fail("", str(error)) from None
    return settings


def oracle_modes(
    mass: np.ndarray, jacobian: np.ndarray, damping: np.ndarray, stiffness: float
) -> np.ndarray:
    r"""Eigenvalues of the oracle's torque-level loop at the goal (module docstring).

    .. math::

        M\delta\ddot q = -K_p J^T J\,\delta q - D_{tot}\,\delta\dot q

    Args:
        mass: M(q*) (n, n). [kg·m²]
        jacobian: J(q*) (m, n). [m/rad]
        damping: D_tot = K_d + B, (n, n). [N·m·s/rad]
        stiffness: K_p. [N/m]
    """
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    system = np.block(
        [
            [np.zeros((n, n)), np.eye(n)],
            [-stiffness * inverse @ (jacobian.T @ jacobian), -inverse @ damping],
        ]
    )
    return np.linalg.eigvals(system)


def _least_damping_ratio(values: np.ndarray) -> float:
    magnitude = np.abs(values)
    kept = values[magnitude > 1e-9 * max(float(np.max(magnitude)), 1.0)]  # self-motions out
    return float(np.min(-kept.real / np.abs(kept))) if kept.size else 1.0


def oracle_gains(
    mass: np.ndarray, jacobian: np.ndarray, plant_damping: np.ndarray, K_d: np.ndarray
) -> TakegakiArimotoGains:
    r"""K_d as given; K_p the largest stiffness with every mode damped ≥ 1/√2 at q*.

    A geometric scan from 10⁻³ to 10⁹ N/m (8 points per decade), then bisection on log K_p at
    the first stiffness that rings more.

    Args:
        mass: M(q*) (n, n). [kg·m²]
        jacobian: J(q*) (m, n). [m/rad]
        plant_damping: the true B, (n,) or (n, n). [N·m·s/rad]
        K_d: the oracle's damping (n,). [N·m·s/rad]
    """
    B = np.asarray(plant_damping, dtype=float)
    total = (np.diag(B) if B.ndim == 1 else B) + np.diag(np.asarray(K_d, dtype=float))

    def damped(log_stiffness: float) -> bool:
        values = oracle_modes(mass, jacobian, total, float(np.exp(log_stiffness)))
        return _least_damping_ratio(values) >= ORACLE_DAMPING_RATIO

    grid = np.log(np.logspace(-3.0, 9.0, 97))
    ok = [damped(x) for x in grid]
    if all(ok):
        return TakegakiArimotoGains(K_p=np.array(np.exp(grid[-1])), K_d=np.asarray(K_d))
    first_bad = ok.index(False)
    low = grid[max(first_bad - 1, 0)]
    high = grid[first_bad]
    for _ in range(40):
        middle = 0.5 * (low + high)
        if damped(middle):
            low = middle
        else:
            high = middle
    return TakegakiArimotoGains(K_p=np.array(float(np.exp(low))), K_d=np.asarray(K_d))


def from_spid(resolved: ResolvedScenario) -> TakegakiArimotoConfig:
    """The oracle with SP-ID's damping and the stiffest well-damped K_p (module docstring).

    Raises:
        ConfigError: the target's inverse kinematics fails, or J(q*) is singular.
    """
    spid, settings = spid_parts(resolved)
    goal = inverse_kinematics(resolved.arm, resolved.target, seed=resolved.q0)
    jacobian = resolved.arm.jacobian(goal.q)
    if not goal.converged or np.linalg.svd(jacobian, compute_uv=False)[-1] < 1e-9:
        raise ConfigError("target", "no regular goal configuration for the oracle's K_p rule")
    gains = settings.gains
    damping = np.asarray(gains.K_v, dtype=float) / np.asarray(gains.Lambda, dtype=float)
    mass = resolved.arm.mass_matrix(goal.q)
    derived = oracle_gains(mass, jacobian, resolved.damping, damping)
    return TakegakiArimotoConfig(
        gains=TakegakiArimotoGainsConfig(
            K_p=float(derived.K_p), K_d=joint_values(np.asarray(derived.K_d))
        ),
        current_loop=current_loop_from_spid(settings),
        estimates=actuator_estimates_from_spid(settings),
        saturation=spid.saturation,
    )


#: The oracle, registered as ``type: ta_pd``; the only type that reads the true model.
TA_PD: ControllerType[TakegakiArimotoConfig, TakegakiArimotoSettings] = register(
    ControllerType(
        name="ta_pd",
        summary=(
            "ORACLE (reads the true model): Takegaki & Arimoto's task-space PD [18] with the "
            "exact J, g, K_N, then a PI current loop"
        ),
        section=TakegakiArimotoConfig,
        resolve=resolve_ta_pd,
        build=build_ta_pd,
        reads_true_model=True,
        from_spid=from_spid,
    )
)
