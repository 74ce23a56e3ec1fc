r"""Why a run did or did not reach its target, as measured on the run's own record.

:func:`diagnose` reads a :class:`~rled_control.results.result.SimulationResult` and its record and
says whether the tip reached the target (within the tolerance, and stayed there to the end)
and, when it did not, the first of these that the record shows, each with the numbers that
show it:

``diverged``, ``stalled``, ``interrupted``
    the run stopped early (the record says when and why);
``still_converging``
    ‖e‖ still falls over the last part of the run: the observed exponential rate λ (a
    least-squares fit of log ‖e‖ against t over the last :data:`FINAL_WINDOW` of the run)
    and the time it would still need, ln(‖e‖/tolerance)/λ;
``joint_limit``
    a joint ends held in its joint-limit barrier zone or at its hard stop (which);
``voltage_saturated``
    a motor's voltage sits at its supply for most of the last part of the run (which);
``singularity``
    the controller's own Jacobian Ĵ(q, θ̂_J) at the end is near-singular: σ_min/σ_max below
    :data:`SINGULAR_RATIO` (the transposed-Jacobian law can rest where Ĵᵀ s(e) = 0, e ≠ 0);
``not_converging``
    none of the above: ‖e‖ does not fall and no cause is identified.

Beside the verdict, :class:`RunChecks` reports what a run should be checked for whether or
not it reached: joint-limit excursions and stop contacts, URDF velocity limits exceeded,
currents above the motors' rating, voltages at their supply, and the first self-collision of
two non-adjacent links (:mod:`rled_control.arm.collision`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.results.result import SimulationResult

__all__ = ["REASONS", "Diagnosis", "RunChecks", "check_run", "diagnose"]

#: The reasons :func:`diagnose` can give, with a sentence each.
REASONS: dict[str, str] = {
    "reached": "within the tolerance to the end",
    "diverged": "the closed loop diverged",
    "stalled": "the solver stalled",
    "interrupted": "the run was interrupted",
    "still_converging": "still converging at the end of the horizon",
    "joint_limit": "held at a joint limit",
    "voltage_saturated": "voltage-saturated",
    "singularity": "near a singularity of Ĵ",
    "not_converging": "not converging, cause not identified",
}
#: Fraction of the run (at least 0.5 s) whose end is examined [-].
FINAL_WINDOW = 0.2
#: Least fitted decay rate of ‖e‖ that counts as still converging [1/s].
CONVERGING_RATE = 0.05  # [1/s]
#: σ_min(Ĵ)/σ_max(Ĵ) below this counts as near a singularity [-].
SINGULAR_RATIO = 0.05
#: Fraction of the final window with a voltage at its supply that counts as saturated [-].
SATURATED_FRACTION = 0.5


@dataclass(frozen=True)
class Diagnosis:
    """Whether a run reached its target, and if not why.

    Attributes:
        reached: ‖e‖ within the tolerance from some time to the end.
        reason: a key of :data:`REASONS`.
        detail: one sentence with the measured numbers.
        rate: the fitted decay rate of ‖e‖ over the final window, or ``None``. [1/s]
        remaining_time: for ``still_converging``, the estimated time still needed. [s]
        joints: the joints the reason is about (at a limit, saturated).
        sigma_ratio: σ_min/σ_max of Ĵ(q, θ̂_J) at the end, when computed.
    """

    reached: bool
    reason: str
    detail: str
    rate: float | None = None
    remaining_time: float | None = None
    joints: tuple[str, ...] = ()
    sigma_ratio: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        data = asdict(self)
        data["joints"] = list(self.joints)
        return data


@dataclass(frozen=True)
class RunChecks:
    """What a run is checked for besides its error.

    Attributes:
        limit_excursions: joint → largest distance beyond its URDF limit. [rad or m]
        stop_contact: joints that touched a hard stop.
        velocity_limit_exceeded: joint → largest |q̇| / URDF velocity limit (> 1 only).
        rated_current_exceeded: joint → largest |I| / rated current (> 1 only).
        voltage_saturated_fraction: fraction of samples with a voltage at its supply.
        self_collision: ``{"time", "pair"}`` of the first collision of two non-adjacent
            links, ``None`` if none; ``"unavailable: <why>"`` without collision geometry.
            Pairs that collide almost everywhere (a URDF's overlapping geometry,
            :func:`rled_control.arm.collision.always_colliding_pairs`) are not reported.
    """

    limit_excursions: dict[str, float]
    stop_contact: tuple[str, ...]
    velocity_limit_exceeded: dict[str, float]
    rated_current_exceeded: dict[str, float]
    voltage_saturated_fraction: float | None
    self_collision: dict[str, Any] | str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        data = asdict(self)
        data["stop_contact"] = list(self.stop_contact)
        return data


def _saturated(result: SimulationResult) -> np.ndarray | None:
    """(N, n) bool: each voltage at its supply (within 0.1 %), or None without a supply."""
    limit = result.record.actuators.voltage_limit
    if limit is None:
        return None
    bound = np.asarray(limit, dtype=float)
    return np.asarray(np.abs(result.u) >= 0.999 * bound)


def _window(result: SimulationResult) -> np.ndarray:
    """Mask of the final window: the last FINAL_WINDOW of the run, at least 0.5 s."""
    end = float(result.t[-1])
    span = max(FINAL_WINDOW * (end - float(result.t[0])), min(0.5, end))
    return np.asarray(result.t >= end - span)


def _decay_rate(result: SimulationResult, window: np.ndarray) -> float | None:
    """Least-squares slope of −log ‖e‖ over the window [1/s] (None for < 3 samples)."""
    t = result.t[window]
    norm = result.error_norm[window]
    if t.size < 3 or not np.all(np.isfinite(norm)) or np.any(norm <= 0):
        return None
    slope = np.polyfit(t - t[0], np.log(norm), 1)[0]
    return float(-slope)


def _believed_sigma_ratio(result: SimulationResult, arm: ArmModel | None) -> float | None:
    """σ_min/σ_max of the controller's Ĵ(q, θ̂_J) at the last sample (None if it has none)."""
    from rled_control.results.believed import KINEMATIC_ESTIMATE, believed_regressor

    regressor = believed_regressor(result, arm)
    if regressor is None:
        return None
    jacobian = regressor.jacobian(result.q[-1], result.estimates[KINEMATIC_ESTIMATE][-1])
    values = np.linalg.svd(jacobian, compute_uv=False)
    return float(values[-1] / values[0]) if values[0] > 0 else 0.0


def _joints_at_limits(result: SimulationResult) -> tuple[str, ...]:
    """Joints ending in the barrier zone of their limit, at their stop, or beyond it."""
    record = result.record
    lower = np.asarray(record.arm.lower_limits, dtype=float)
    upper = np.asarray(record.arm.upper_limits, dtype=float)
    span = upper - lower
    barrier = record.controller.settings.get("limit_avoidance")
    if barrier:
        width = np.asarray(barrier["width"], dtype=float)
    else:
        width = np.where(np.isfinite(span), 0.02 * np.where(np.isfinite(span), span, 0.0), 0.0)
    q = result.q[-1]
    held = np.isfinite(span) & ((q >= upper - width) | (q <= lower + width))
    return tuple(name for name, flag in zip(result.joint_names, held, strict=True) if flag)


def diagnose(
    result: SimulationResult, tolerance: float = 1e-3, arm: ArmModel | None = None
) -> Diagnosis:
    """Whether ``result`` reached its target within ``tolerance`` [m], and if not why.

    Args:
        result: the run.
        tolerance: the error band [m].
        arm: the arm, if at hand (else rebuilt from the record, for the ``singularity``
            check only).
    """
    divergence = result.divergence
    if result.t.size == 0:
        kind = "diverged" if divergence is None else divergence.kind
        when = (
            "" if divergence is None else f" at t = {divergence.time:.4g} s ({divergence.reason})"
        )
        return Diagnosis(False, kind, f"{REASONS[kind]}{when}; the record is empty")
    settling = result.settling_time(tolerance)
    final = float(result.error_norm[-1])
    if divergence is not None:
        kind = divergence.kind
        return Diagnosis(
            False,
            kind,
            f"{REASONS[kind]} at t = {divergence.time:.4g} s ({divergence.reason}); "
            f"‖e‖ = {final:.3g} m then",
        )
    if settling is not None:
        return Diagnosis(
            True, "reached", f"within {1e3 * tolerance:g} mm from t = {settling:.4g} s"
        )
    window = _window(result)
    rate = _decay_rate(result, window)
    if rate is not None and rate >= CONVERGING_RATE:
        remaining = math.log(final / tolerance) / rate
        return Diagnosis(
            False,
            "still_converging",
            f"‖e‖ = {final:.3g} m at the end, falling at {rate:.3g} 1/s: about "
            f"{remaining:.3g} s more to reach {1e3 * tolerance:g} mm",
            rate=rate,
            remaining_time=remaining,
        )
    held = _joints_at_limits(result)
    if held:
        return Diagnosis(
            False,
            "joint_limit",
            f"‖e‖ = {final:.3g} m and not falling; held at the limit of {list(held)}",
            rate=rate,
            joints=held,
        )
    saturated = _saturated(result)
    if saturated is not None:
        share = np.mean(saturated[window], axis=0)
        hot = tuple(
            name
            for name, value in zip(result.joint_names, share, strict=True)
            if value >= SATURATED_FRACTION
        )
        if hot:
            return Diagnosis(
                False,
                "voltage_saturated",
                f"‖e‖ = {final:.3g} m; the voltage of {list(hot)} is at its supply for "
                f"{100 * float(np.max(share)):.0f} % of the run's end",
                rate=rate,
                joints=hot,
            )
    ratio = _believed_sigma_ratio(result, arm)
    if ratio is not None and ratio < SINGULAR_RATIO:
        return Diagnosis(
            False,
            "singularity",
            f"‖e‖ = {final:.3g} m and not falling; Ĵ(q, θ̂_J) is near-singular there "
            f"(σ_min/σ_max = {ratio:.3g})",
            rate=rate,
            sigma_ratio=ratio,
        )
    return Diagnosis(
        False,
        "not_converging",
        f"‖e‖ = {final:.3g} m and not falling (fitted rate "
        f"{'-' if rate is None else f'{rate:.3g}'} 1/s), no joint at a limit, no voltage "
        "saturated, Ĵ well-conditioned"
        + ("" if ratio is None else f" (σ_min/σ_max = {ratio:.3g})"),
        rate=rate,
        sigma_ratio=ratio,
    )


def check_run(
    result: SimulationResult, arm: ArmModel | None = None, collisions: bool = True
) -> RunChecks:
    """The checks of :class:`RunChecks` on ``result``.

    Args:
        result: the run.
        arm: the arm, if at hand (else rebuilt from the record for the collision check).
        collisions: also look for self-collisions (loads the collision meshes).
    """
    record = result.record
    names = result.joint_names
    velocity_limits = np.asarray(record.arm.velocity_limits or [np.inf] * len(names))
    peak_speed = np.max(np.abs(result.qd), axis=0) if result.t.size else np.zeros(len(names))
    with np.errstate(divide="ignore", invalid="ignore"):
        speed_ratio = peak_speed / velocity_limits
    velocity = {
        name: float(value)
        for name, value in zip(names, speed_ratio, strict=True)
        if np.isfinite(value) and value > 1.0
    }
    rating = record.actuators.rated_current
    current: dict[str, float] = {}
    if rating is not None and result.t.size:
        ratio = np.max(np.abs(result.I), axis=0) / np.asarray(rating, dtype=float)
        current = {
            name: float(value) for name, value in zip(names, ratio, strict=True) if value > 1.0
        }
    saturated = _saturated(result)
    share = None if saturated is None or not result.t.size else float(np.mean(np.any(saturated, 1)))
    contact: tuple[str, ...] = ()
    if record.stops is not None and result.t.size:
        depth = np.max(record.stops.penetration(result.q), axis=0)
        contact = tuple(name for name, value in zip(names, depth, strict=True) if value > 0)
    collision: dict[str, Any] | str | None = None
    if collisions and result.t.size:
        collision = _first_collision(result, arm)
    return RunChecks(
        limit_excursions=result.joint_limit_violations(),
        stop_contact=contact,
        velocity_limit_exceeded=velocity,
        rated_current_exceeded=current,
        voltage_saturated_fraction=share,
        self_collision=collision,
    )


def _first_collision(result: SimulationResult, arm: ArmModel | None) -> dict[str, Any] | str | None:
    from rled_control.arm.collision import SelfCollisionChecker

    model = arm if arm is not None else result.record.arm.load()
    checker = SelfCollisionChecker(model, ignore_always_colliding=True)
    if not checker.available:
        return f"unavailable: {checker.reason}"
    found = checker.first_collision(result.t, result.q)
    if found is None:
        return None
    return {"time": float(found.time), "pair": list(found.pair)}
