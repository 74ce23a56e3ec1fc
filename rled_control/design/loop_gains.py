r"""The SP-ID loops for a given α: damping D, filter Λ, K_v, K_I and k_p (:class:`GainStructure`).

**Two limits of the law with diagonal gains.** Near the target the outer loop is
:math:`\dot q_r = -\alpha \hat J^T \hat J\, \delta q`: task direction i converges at
:math:`\alpha\sigma_i^2`, so the rates spread as :math:`\kappa^2 = (\sigma_{\max}/\sigma_{\min})^2`
(random targets in the middle half of the joint ranges have κ > 10 for 10-45 % of the
arms' targets). And the loop :math:`M\ddot q + D\dot q + (k_p + \alpha D)\hat J^T \hat J q = 0`
(D = K_v/Λ) carries the non-symmetric stiffness :math:`\alpha D \hat J^T \hat J`: with a
diagonal D on a coupled inertia it *flutters* (lightly damped or unstable oscillation,
25-60 rad/s on the arms studied) unless the velocity loop :math:`M^{-1}D` is faster than
:math:`\alpha\sigma^2` in every direction the task couples, while the diagonal D spreads
:math:`M^{-1}D` over a factor 20-200 (the arms' joint-space inertia). How α is chosen within
these limits is :mod:`rled_control.design.spid_rules`.

**The loops for a given α**, with :math:`A = \alpha\bar\sigma^2` and :math:`\mu_j` the joint's
lightest effective inertia :math:`1/\max_{\mathcal P}(M^{-1})_{jj}`:

.. math::

    D_j = \min\big(c\,\bar M_j,\ \omega_c\,\mu_j,\
        5\,\hat K_{N,j} I_{\mathrm{rated}}/\omega_{\mathrm{ref}}\big),
    \quad c = 2 \max_{\mathcal P,\,i} \alpha\sigma_i^2\,
        \frac{d_i^T M d_i}{d_i^T \bar M d_i},\\
    \Lambda_j = \max(8A,\ 2 D_j/\mu_j), \quad K_{v,j} = \Lambda_j D_j, \quad
    K_{I,j} = \max(r D_j,\ 2\bar G'_j), \quad k_p = \tfrac12 \alpha \min_j D_j,

(:math:`d_i` the right singular vectors of Ĵ): the velocity loop along each task direction twice
its outer rate; each joint's own loop within the current loop; a full-speed step of the
reference answered with at most five times the rated torque (without this cap the
reference's step at t = 0 asked for 10× the rating, the supply clipped, and the solver
crawled); the filter (10) faster than the velocity loop and than Routh's bound
:math:`a < \Lambda K_v/(K_v + K_I)`; the integral spring above twice the gravity
stiffness :math:`\bar G'_j = \max_{\mathcal Q} \sum_k |\partial g_j / \partial q_k|`. The
paper's sufficient condition (20), :math:`\tfrac12 k_p c > \alpha^2 \lambda_m`, would need
:math:`k_p \sim 10^4`-:math:`10^5` N/m with these α and is not used (``rled-control check``
evaluates it, with (33) and (34), beside the exact local test).

**The current loop**: :math:`K_D` = :data:`CURRENT_GAIN_RATIO` :math:`\hat R`; in sampled-data
mode at a rate 1/h, :math:`h(\hat R + K_D)/\hat L` and :math:`h\Lambda` at most
:data:`CURRENT_STEP_FRACTION` (forward Euler of (10) well inside its limit 2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "CURRENT_GAIN_RATIO",
    "CURRENT_STEP_FRACTION",
    "FASTEST_OUTER_RATE",
    "FILTER_RATIO",
    "GRAVITY_STIFFNESS_MARGIN",
    "INTEGRAL_RATE",
    "JOINT_FILTER_RATIO",
    "LEAST_DAMPING",
    "OUTER_RATE_RATIO",
    "TASK_STIFFNESS_RATIO",
    "TORQUE_STEP_RATIO",
    "VELOCITY_CAP",
    "VELOCITY_RATIO",
    "GainStructure",
]

#: Current-loop gain K_D per unit of R̂ [-] (K_D = 10 R̂).
CURRENT_GAIN_RATIO = 10.0
#: Sampled-data current loop: h (R̂ + K_D)/L̂ at most this [-].
CURRENT_STEP_FRACTION = 0.5
#: r = K_I / D, the rate of the integral (slowest) mode [1/s].
INTEGRAL_RATE = 1.5  # [1/s]
#: Outer rate α σ_min(Ĵ(q_goal))² at the believed goal, per unit of r [-].
OUTER_RATE_RATIO = 3.0
#: Largest outer rate α σ² anywhere on the path to the goal [1/s].
FASTEST_OUTER_RATE = 100.0  # [1/s]
#: Λ per unit of the fastest outer rate A = α σ̄² [-] (Routh: A < Λ K_v/(K_v + K_I)).
FILTER_RATIO = 8.0
#: Each joint's Λ_j at least this times its own velocity-loop rate D_j / μ_j [-].
JOINT_FILTER_RATIO = 2.0
#: Velocity loop along each singular direction per unit of its outer rate [-].
VELOCITY_RATIO = 2.0
#: A joint's own velocity loop D_j / μ_j at most this fraction of the current loop [-].
VELOCITY_CAP = 1.0
#: A joint's velocity-loop answer to a full-speed step, D_j ω_ref, at most this times its
#: rated torque K̂_N I_rated [-].
TORQUE_STEP_RATIO = 5.0
#: k_p per unit of α min_j D_j [-].
TASK_STIFFNESS_RATIO = 0.5
#: K_I,j ≥ this times the gravity-stiffness bound Ḡ'_j [-].
GRAVITY_STIFFNESS_MARGIN = 2.0
#: Least damping ratio of the linearised design loop that α may give [-].
LEAST_DAMPING = 0.12


@dataclass(frozen=True)
class GainStructure:
    """The gain rule for a given α (module docstring): D, Λ, K_v, K_I, k_p."""

    jacobians: list[np.ndarray]
    masses: list[np.ndarray]
    inertia: np.ndarray
    lightest: np.ndarray
    cap: np.ndarray
    gravity_stiffness: np.ndarray
    sigma_max: float
    sample_rate: float | None

    def gains(self, alpha: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """(K_v, K_I, Λ, k_p, D) for α."""
        fastest = alpha * self.sigma_max**2
        # D = c diag(M̄): along each singular direction d_i of Ĵ the velocity loop
        # dᵀDd / dᵀMd is VELOCITY_RATIO times its outer rate α σ_i²; capped per joint
        scale = 0.0
        for jacobian, mass in zip(self.jacobians, self.masses, strict=True):
            _, values, directions = np.linalg.svd(jacobian)
            for value, direction in zip(values, directions, strict=False):
                quotient = (direction @ mass @ direction) / (direction @ (self.inertia * direction))
                scale = max(scale, alpha * value**2 * quotient)
        damping = np.minimum(VELOCITY_RATIO * scale * self.inertia, self.cap)
        Lambda = np.maximum(FILTER_RATIO * fastest, JOINT_FILTER_RATIO * damping / self.lightest)
        if self.sample_rate is not None:  # forward Euler of (10): h Λ well inside its limit 2
            Lambda = np.minimum(Lambda, CURRENT_STEP_FRACTION * self.sample_rate)
        K_v = Lambda * damping
        K_I = np.maximum(INTEGRAL_RATE * damping, GRAVITY_STIFFNESS_MARGIN * self.gravity_stiffness)
        k_p = TASK_STIFFNESS_RATIO * alpha * float(np.min(damping))
        return K_v, K_I, Lambda, k_p, damping
