r"""Step 1's projection bounds (14)-(15) applied to the estimates θ̂_J and θ̂_K in a state.

The projections Φ₁ (14) and Φ₂ (15) act on the rates
(:mod:`rled_control.controllers.parts.projection`); what this module holds acts on the
estimates themselves, as :class:`~rled_control.controllers.desired_current.law.DesiredCurrentLaw`
(and through it SP-ID and the cascades) uses them:

* the checks that θ̂_J(0) and θ̂_K(0) start inside their bounds (:func:`check_theta_J`,
  :func:`check_theta_K`);
* the box of the hot path's conservative "strictly inside" test (:func:`interior_box`);
* the projection of an integrator's state onto the bounds: :func:`projected` (the estimates
  alone, any leading axes), :func:`project_state` (a state vector, with the restart band of
  :meth:`rled_control.controllers.base.Controller.project_state`) and
  :func:`project_in_place` (the discrete counterpart of (14)-(15) after a forward-Euler step).

.. math::

    \Pi(\hat\theta_J) = \min(\max(\hat\theta_J, \theta_{J,\min}), \theta_{J,\max}), \qquad
    \Pi(\hat\theta_K) = \max(\hat\theta_K, \theta_{K,\min})
"""

from __future__ import annotations

import numpy as np

from rled_control.controllers.desired_current.values import StepOneSlices
from rled_control.controllers.protocols import ProjectionBounds
from rled_control.errors import OutsideBoundsError

__all__ = [
    "check_theta_J",
    "check_theta_K",
    "interior_box",
    "project_in_place",
    "project_state",
    "projected",
]


def check_theta_J(
    theta_J0: np.ndarray,
    bounds: ProjectionBounds,
    parameter_names: tuple[str, ...],
) -> None:
    """Refuse a θ̂_J(0) (l,) outside [θ_J,min, θ_J,max].

    Raises:
        OutsideBoundsError: naming the first entry outside, its value and the bound.
    """
    outside = (theta_J0 < bounds.theta_J_min) | (theta_J0 > bounds.theta_J_max)
    if np.any(outside):
        names = [p for p, o in zip(parameter_names, outside, strict=True) if o]
        index = int(np.flatnonzero(outside)[0])
        below = bool(theta_J0[index] < bounds.theta_J_min[index])
        raise OutsideBoundsError(
            "theta_J",
            theta_J0.tolist(),
            f"initial estimate outside its projection bounds for {names}: "
            f"[{bounds.theta_J_min.tolist()}, {bounds.theta_J_max.tolist()}]",
            index=index,
            entry=parameter_names[index],
            entry_value=float(theta_J0[index]),
            bound_name="theta_J_min" if below else "theta_J_max",
            bound=float((bounds.theta_J_min if below else bounds.theta_J_max)[index]),
        )


def check_theta_K(theta_K0: np.ndarray, bounds: ProjectionBounds) -> None:
    """Refuse a θ̂_K(0) (n,) with an entry below θ_K,min.

    Raises:
        OutsideBoundsError: naming the first entry below, its value and the bound.
    """
    if np.any(theta_K0 < bounds.theta_K_min):
        index = int(np.flatnonzero(theta_K0 < bounds.theta_K_min)[0])
        raise OutsideBoundsError(
            "theta_K",
            theta_K0.tolist(),
            f"must be >= theta_K_min = {bounds.theta_K_min}",
            index=index,
            entry=None,
            entry_value=float(theta_K0[index]),
            bound_name="theta_K_min",
            bound=float(bounds.theta_K_min),
        )


def interior_box(bounds: ProjectionBounds, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The (mid, half) of the hot path's test "θ̂_J, θ̂_K strictly inside their bounds".

    The test is ``|θ̂ − mid| < half`` on the contiguous block [θ̂_J, θ̂_K] (l + n,),
    conservative (it may send an interior estimate through the exact projections, never the
    reverse): infinite bounds are replaced by finite surrogates 1e6 beyond the other bound
    (θ̂_K: [θ_K,min, θ_K,min + 2e6]).
    """
    lower = np.concatenate((bounds.theta_J_min, np.full(n, bounds.theta_K_min)))
    upper = np.concatenate((bounds.theta_J_max, np.full(n, np.inf)))
    other = np.where(np.isfinite(upper), upper, np.where(np.isfinite(lower), lower, 0.0))
    lower_s = np.where(np.isfinite(lower), lower, other - 1e6)
    other = np.where(np.isfinite(lower), lower, np.where(np.isfinite(upper), upper, 0.0))
    upper_s = np.where(np.isfinite(upper), upper, other + 2e6)
    return 0.5 * (lower_s + upper_s), 0.5 * (upper_s - lower_s) * (1.0 - 1e-12)


def projected(
    theta_J: np.ndarray,
    theta_K: np.ndarray,
    bounds: ProjectionBounds,
) -> tuple[np.ndarray, np.ndarray]:
    """θ̂_J and θ̂_K (any leading axes) projected onto their bounds, as the law uses them.

    An ODE solver may step the integrator's state past a bound by its tolerance; the
    law then uses the projection.
    """
    return (
        np.clip(theta_J, bounds.theta_J_min, bounds.theta_J_max),
        np.maximum(theta_K, bounds.theta_K_min),
    )


def project_state(
    state: np.ndarray,
    slices: StepOneSlices,
    bounds: ProjectionBounds,
    rate: np.ndarray | None = None,
    rtol: float = 0.0,
    atol: float = 0.0,
) -> np.ndarray:
    """``state`` itself when θ̂_J and θ̂_K are inside their bounds, else a projected copy.

    With ``rate`` (the state's derivative), an estimate less than ``atol + rtol·|bound|``
    inside a bound whose rate pushes it out through the bound is moved onto it as well
    (why: :meth:`rled_control.controllers.base.Controller.project_state`).

    Args:
        state: a controller state whose head is ``[v, z, θ̂_J, θ̂_K]``.
        slices: where θ̂_J and θ̂_K lie in it.
        bounds: the projection bounds (14)-(15).
        rate: the state's derivative, or ``None`` (no band).
        rtol: the band's relative width.
        atol: the band's absolute width.
    """
    theta_J_min, theta_J_max = bounds.theta_J_min, bounds.theta_J_max
    theta_J = state[slices.theta_J]
    theta_K = state[slices.theta_K]
    inside = (
        np.all(theta_J >= theta_J_min)
        and np.all(theta_J <= theta_J_max)
        and np.all(theta_K >= bounds.theta_K_min)
    )
    lower_K = np.broadcast_to(bounds.theta_K_min, theta_K.shape)
    rate_J = np.zeros_like(theta_J) if rate is None else rate[slices.theta_J]
    rate_K = np.zeros_like(theta_K) if rate is None else rate[slices.theta_K]
    rising = _about_to_cross(theta_J, rate_J, theta_J_max, 1.0, rtol, atol)
    falling = _about_to_cross(theta_J, rate_J, theta_J_min, -1.0, rtol, atol)
    falling_K = _about_to_cross(theta_K, rate_K, lower_K, -1.0, rtol, atol)
    near = bool(rising.any() or falling.any() or falling_K.any())
    if inside and not near:
        return state
    result = np.array(state, dtype=float)
    project_in_place(result, slices, bounds)
    projected_J = result[slices.theta_J]
    projected_J[rising] = theta_J_max[rising]
    projected_J[falling] = theta_J_min[falling]
    result[slices.theta_K][falling_K] = lower_K[falling_K]
    return result


def project_in_place(state: np.ndarray, slices: StepOneSlices, bounds: ProjectionBounds) -> None:
    """Clip θ̂_J into [θ_min, θ_max] and θ̂_K to ≥ theta_K_min in a state vector.

    The discrete counterpart of (14)-(15) after a forward-Euler step.
    """
    theta_J = state[slices.theta_J]
    np.minimum(theta_J, bounds.theta_J_max, out=theta_J)
    np.maximum(theta_J, bounds.theta_J_min, out=theta_J)
    theta_K = state[slices.theta_K]
    np.maximum(theta_K, bounds.theta_K_min, out=theta_K)


def _about_to_cross(
    theta: np.ndarray,
    rate: np.ndarray,
    bound: np.ndarray,
    side: float,
    rtol: float,
    atol: float,
) -> np.ndarray:
    """Estimates inside a finite bound by at most ``atol + rtol·|bound|``, pushed out through it.

    ``side`` is +1 for an upper bound, −1 for a lower one; a zero ``rate`` pushes nothing.
    """
    bound = np.asarray(bound, dtype=float)
    finite = np.isfinite(bound)
    band = atol + rtol * np.abs(np.where(finite, bound, 0.0))
    gap = side * (np.where(finite, bound, 0.0) - theta)  # > 0 inside
    return np.asarray(finite & (gap > 0.0) & (gap <= band) & (side * rate > 0.0))
