r"""The Lyapunov terms a reference on a believed path adds (docs/DESIGN.md section 12).

With a reference path (:class:`~rled_control.controllers.parts.reference_path.ReferencePath`)
step 1 regulates to the moving set-point :math:`X_r(\tau)` with the feed-forward and the
null-space term in y:

.. math::

    e = X - X_r(\tau), \qquad y = y_0 + \delta_{ff} + \delta_N, \qquad
    y_0 = \dot q + \alpha p, \qquad \delta_{ff} = -\phi\,\dot q_p(\tau), \qquad
    \delta_N = \alpha k_N c(\tau) (I - \hat J^{+}\hat J)(q - q_p(\tau)).

:math:`V_1` (18), :math:`V_2` (43) and :math:`W_1` (23) keep their form
(:mod:`rled_control.analysis.lyapunov`), evaluated at the moving e (W₁ of (13c) keeps the law's
y in its two Δθ_K terms, which then still cancel each other); the current coupling and the
stops' term become :math:`y_0^T K_N\tilde I` and :math:`y_0^T\tau_{\mathrm{stop}}`, with
:math:`y_0` the combination :math:`\dot q + \alpha p` that V₁'s kinetic and cross terms
produce (the law's y without a path). Differentiating along the closed loop then gives, besides
the terms of :mod:`~rled_control.analysis.lyapunov`, exactly these (:class:`PathTerms`):

* ``path_reference``, from :math:`\dot e = J\dot q - \dot X_r` in :math:`k_p\sum S_i(e_i)`:
  :math:`-k_p\, s^T \dot X_r`;
* ``path_cross``, from the same :math:`\dot X_r` in :math:`\dot p` of the cross term
  :math:`\alpha\dot q^T M p`: :math:`-\alpha\, (s'(e)\odot\dot X_r)^T \hat J M \dot q`;
* ``path_feed_forward`` and ``path_null_space``, from :math:`\delta = \delta_{ff}`,
  :math:`\delta_N` in :math:`\dot z = y` and :math:`\dot v = -\Lambda v + y`: with the paper's
  weights (13) :math:`\delta^T K_N\hat K_N^{-1}(K_v v + K_I z)`; with the complete law (13c)
  :math:`\delta^T(K_v v + K_I (z - z^*)) + \Delta\theta_K^T \hat K_N^{-1}\operatorname{diag}
  (\delta)\, w` (its rate uses the law's y, the closed loop gives :math:`y_0`);
* ``path_current`` (:math:`\dot V_2` only): (40) cancels :math:`y^T K_N\tilde I` with the law's
  y, :math:`\dot V_1` holds :math:`y_0^T K_N\tilde I`; the rest is
  :math:`-(\delta_{ff} + \delta_N)^T K_N \tilde I`.

Nothing arises through Y_J or the θ̂_J law: (27) regresses :math:`(J - \hat J)\dot q`, which is
:math:`\dot e - \hat{\dot e}` with the controller's own :math:`\dot X_r` cancelling; for the same
reason the item-3 term D keeps its form. For τ ≥ T* every path term is exactly 0
(:math:`\dot q_p = 0`, :math:`X_r = X_d`, c = 0 to the bit).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from rled_control.analysis.lyapunov import LyapunovModel
    from rled_control.controllers.parts.reference_path import ReferencePath
    from rled_control.controllers.spid import SPIDController

__all__ = [
    "PATH_TERMS",
    "PathSetPoint",
    "PathTerms",
    "near_a_knot",
    "path_clock",
    "path_offsets",
    "path_set_point",
    "path_terms",
]

Array = np.ndarray

#: The named terms of a reference path, in :class:`PathTerms` order (V̇₁ has all but the last).
PATH_TERMS = ("path_reference", "path_cross", "path_feed_forward", "path_null_space")


class PathSetPoint(NamedTuple):
    """The moving set-point at the controller's clock τ (the equations of the module).

    Attributes:
        tau: τ. [s]
        X_r: X_r(τ) (m,). [m]
        X_r_dot: Ẋ_r(τ) = Ĵ(q_p, θ_p) q̇_p (m,). [m/s]
        q_p: q_p(τ) (n,).
        q_p_dot: q̇_p(τ) (n,).
        active: c(τ), 1.0 before T*, 0.0 from T* on.
        path: the reference path.
    """

    tau: float
    X_r: Array
    X_r_dot: Array
    q_p: Array
    q_p_dot: Array
    active: float
    path: ReferencePath


class PathTerms(NamedTuple):
    """The terms a reference path adds to V̇₁ and V̇₂, each in W (module docstring).

    Attributes:
        path_reference: −k_p sᵀẊ_r (V̇₁, V̇₂).
        path_cross: −α (s' ⊙ Ẋ_r)ᵀ Ĵ M q̇ (V̇₁, V̇₂).
        path_feed_forward: δ_ff through ż, v̇ (and (13c)'s rate) (V̇₁, V̇₂).
        path_null_space: δ_N through ż, v̇ (and (13c)'s rate) (V̇₁, V̇₂).
        path_current: −(δ_ff + δ_N)ᵀ K_N Ĩ (V̇₂ only).
    """

    path_reference: float
    path_cross: float
    path_feed_forward: float
    path_null_space: float
    path_current: float


#: No path: every term 0.
NO_PATH_TERMS = PathTerms(0.0, 0.0, 0.0, 0.0, 0.0)


def path_clock(controller: SPIDController, state: Array) -> float:
    """τ, the controller's clock, from its state (the block after θ̂_K)."""
    slices = controller.desired_current_law.slices
    tau = getattr(slices, "tau", None)
    if tau is None:  # the layout [v, z, θ̂_J, θ̂_K, τ, θ̂_L, θ̂_R, θ̂_KE, θ̂_K'N]
        return float(state[slices.theta_K.stop])
    return float(np.asarray(state[tau]).reshape(-1)[0])


def path_set_point(controller: SPIDController, state: Array) -> PathSetPoint | None:
    """X_r(τ), Ẋ_r(τ), q_p(τ), q̇_p(τ) and c(τ) at a controller state; ``None`` without a path.

    Written from the equations (reference_path.py), not from the law's code:
    X_r = X_d + h(q_p(τ), θ_p) − h(q_p(T*), θ_p).
    """
    path = controller.desired_current_law.reference_path
    if path is None:
        return None
    regressor = controller.regressor
    tau = path_clock(controller, state)
    q_p, q_p_dot = path.trajectory.evaluate(tau)
    q_end, _ = path.trajectory.evaluate(path.end_time)
    X_r = controller.target + (
        regressor.position(q_p, path.theta_J) - regressor.position(q_end, path.theta_J)
    )
    X_r_dot = regressor.jacobian(q_p, path.theta_J) @ q_p_dot
    active = 1.0 if tau < path.end_time else 0.0
    return PathSetPoint(tau, X_r, X_r_dot, q_p, q_p_dot, active, path)


def near_a_knot(controller: SPIDController, state: Array, reach: float) -> bool:
    """Whether τ lies within ``reach`` of a knot of the path (q̈_p jumps there; 0 at τ = 0, T*).

    V is C¹ in τ but not C² at a knot, so a centred difference of V along the right-hand
    side that straddles one errs by O(step × the jump); a one-sided one does not.
    """
    path = controller.desired_current_law.reference_path
    if path is None:
        return False
    tau = path_clock(controller, state)
    return bool(np.any(np.abs(path.trajectory.times - tau) < reach))


def path_offsets(
    set_point: PathSetPoint, J_hat: Array, q: Array, alpha: float
) -> tuple[Array, Array]:
    """(δ_ff, δ_N): the feed-forward −φ q̇_p and the null-space term α p_N in y.

    p_N = k_N c (I − Ĵ⁺Ĵ)(q − q_p) with the exact projector, Ĵ⁺ = Ĵᵀ(ĴĴᵀ)⁻¹, only when
    n > m and k_N > 0.
    """
    path = set_point.path
    n, m = J_hat.shape[1], J_hat.shape[0]
    feed_forward = -set_point.q_p_dot if path.feed_forward else np.zeros(n)
    null_space = np.zeros(n)
    if path.null_space_gain > 0.0 and n > m and set_point.active > 0.0:
        projector = np.eye(n) - J_hat.T @ np.linalg.solve(J_hat @ J_hat.T, J_hat)
        null_space = (
            alpha * path.null_space_gain * set_point.active * (projector @ (q - set_point.q_p))
        )
    return feed_forward, null_space


def path_terms(
    model: LyapunovModel,
    part: Mapping[str, object],
    set_point: PathSetPoint,
    offsets: tuple[Array, Array],
    *,
    mass: Array,
    I_tilde: Array,  # noqa: N803 (paper symbol)
) -> PathTerms:
    """The named path terms of the module docstring at one state.

    Args:
        model: what V and W read (:class:`~rled_control.analysis.lyapunov.LyapunovModel`).
        part: the common quantities at the state (s, s', Ĵ, p, q̇, v, z, θ̂_K at the moving e).
        set_point: the moving set-point at τ.
        offsets: (δ_ff, δ_N) of :func:`path_offsets`.
        mass: the true M(q) (n, n).
        I_tilde: I − I_d (n,).
    """
    controller, gains = model.controller, model.gains
    k_p, alpha = float(controller.gains.k_p), float(controller.gains.alpha)
    s, s_prime, J_hat, p, qd, v, z, theta_K = (
        np.asarray(part[name], dtype=float)
        for name in ("s", "s_prime", "J_hat", "p", "qd", "v", "z", "theta_K")
    )
    K_N = model.plant.actuators.torque_constant
    K_v, K_I = gains["K_v"], gains["K_I"]
    w = k_p * p + K_v * v + K_I * z  # the actual z: I_d's
    z_centred = z if model.rest_z is None else z - model.rest_z
    delta_K = K_N - theta_K
    X_r_dot = set_point.X_r_dot
    reference = -k_p * float(s @ X_r_dot)
    cross = -alpha * float((s_prime * X_r_dot) @ (J_hat @ (mass @ qd)))

    def through_y(delta: Array) -> float:
        if model.complete:  # constant weights; (13c)'s rate has the law's y
            return float(delta @ (K_v * v + K_I * z_centred)) + float(
                np.sum(delta_K * delta * w / theta_K)
            )
        return float(delta @ (K_N / theta_K * (K_v * v + K_I * z_centred)))

    feed_forward, null_space = offsets
    current = -float((feed_forward + null_space) @ (K_N * I_tilde))
    return PathTerms(reference, cross, through_y(feed_forward), through_y(null_space), current)
