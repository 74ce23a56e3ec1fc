r"""The nominal model over a seeded workspace sample: the bounds the default rules read.

Every rule of :mod:`rled_control.design` reads the nominal arm (the URDF's inertias, gravity
and joint limits) on the same seeded sample :math:`\mathcal Q` of :data:`SAMPLE_COUNT`
configurations inside the joint limits (:func:`workspace_sample`): the largest inertia
:math:`\bar M_j = \max_{\mathcal Q} M_{jj}`, the worst gravity torque
:math:`G_j = \max_{\mathcal Q}|g_j|`, the gravity stiffness
:math:`\bar G'_j = \max_{\mathcal Q} \sum_k |\partial g_j / \partial q_k|` (forward differences
of step :data:`GRAVITY_STEP`), :math:`\bar\sigma = \max_{\mathcal Q}\sigma_{\max}(J)` and the
:math:`\lambda_m` of the paper's condition (20) (:class:`ArmBounds`). A tip whose Jacobian
vanishes on the whole sample cannot be steered, and :func:`check_tip_moves` refuses it.

:func:`arm_bounds` depends on the arm's content and the seed only: it is computed once per
process for each (:func:`~rled_control.arm.derived.content_key`, seed) and served as copies
(:data:`ARM_BOUNDS`), so that a sweep's runs on one arm do not redo its 64-configuration sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled_control.arm.derived import DerivedCache, content_key
from rled_control.arm.model import ArmModel
from rled_control.errors import StationaryTipError

__all__ = [
    "ARM_BOUNDS",
    "GRAVITY_STEP",
    "SAMPLE_COUNT",
    "STATIONARY_TIP",
    "ArmBounds",
    "arm_bounds",
    "check_tip_moves",
    "gravity_stiffness_at",
    "gravity_torque_bound",
    "joint_inertia_bound",
    "workspace_sample",
]

#: Number of seeded configurations the rules are evaluated on.
SAMPLE_COUNT = 64
#: Finite-difference step of the gravity stiffness [rad] or [m].
GRAVITY_STEP = 1e-5
#: σ_max(J) at or below this on the whole sample counts as a tip that does not move
#: [m/rad or m/m]: rounding leaves ~1e-16 where J is exactly zero, while any real lever arm
#: (a micrometre at least) gives 1e-6 or more.
STATIONARY_TIP = 1e-12


@dataclass(frozen=True)
class ArmBounds:
    r"""Bounds of the nominal model over the workspace sample :math:`\mathcal Q`.

    Attributes:
        inertia: M̄_j = max M_jj (n,) [kg·m² or kg].
        gravity: G_j = max |g_j| (n,) [N·m or N].
        gravity_stiffness: Ḡ'_j = max Σ_k |∂g_j/∂q_k| (n,) [N·m/rad].
        sigma_max: σ̄ = max σ_max(J) [m/rad].
        lambda_m: max λ_max(J M Jᵀ).
    """

    inertia: np.ndarray
    gravity: np.ndarray
    gravity_stiffness: np.ndarray
    sigma_max: float
    lambda_m: float

    def copy(self) -> ArmBounds:
        """The same bounds in new arrays."""
        return ArmBounds(
            self.inertia.copy(),
            self.gravity.copy(),
            self.gravity_stiffness.copy(),
            self.sigma_max,
            self.lambda_m,
        )


#: The bounds of each arm content and seed computed in this process (:func:`arm_bounds`).
ARM_BOUNDS: DerivedCache[ArmBounds] = DerivedCache()


def workspace_sample(arm: ArmModel, count: int = SAMPLE_COUNT, seed: int = 0) -> np.ndarray:
    """Seeded configurations (count, n) inside the joint limits (±π where there are none)."""
    lower = np.where(np.isfinite(arm.lower_limits), arm.lower_limits, -np.pi)
    upper = np.where(np.isfinite(arm.upper_limits), arm.upper_limits, np.pi)
    rng = np.random.default_rng(seed)
    return rng.uniform(lower, upper, size=(count, arm.n))


def check_tip_moves(arm: ArmModel, start: np.ndarray | None = None, seed: int = 0) -> float:
    """σ̄ = max σ_max(J) over :func:`workspace_sample` (and ``start``); refuse a tip that is still.

    Returns:
        σ̄ [m/rad or m/m].

    Raises:
        StationaryTipError: σ̄ ≤ :data:`STATIONARY_TIP` (J = 0 on the whole sample: the tip
            lies on the joints' axes, or moves only off the task axes).
    """
    sample = workspace_sample(arm, seed=seed)
    if start is not None:
        sample = np.vstack([np.asarray(start, dtype=float)[None, :], sample])
    largest = max(float(np.linalg.norm(arm.jacobian(q), 2)) for q in sample)
    if not largest > STATIONARY_TIP:
        raise StationaryTipError(
            arm.tip, arm.task_axes, len(sample), largest, "a seeded workspace sample"
        )
    return largest


def arm_bounds(arm: ArmModel, seed: int = 0) -> ArmBounds:
    """The bounds :class:`ArmBounds` over :func:`workspace_sample` (finite-difference ∂g/∂q).

    Computed once per arm content and seed in a process (:data:`ARM_BOUNDS`); a copy returned.
    """
    key = (content_key(arm), int(seed))
    return ARM_BOUNDS.get(key, lambda: _sampled_bounds(arm, int(seed))).copy()


def _sampled_bounds(arm: ArmModel, seed: int) -> ArmBounds:
    """:func:`arm_bounds` computed on the sample."""
    n = arm.n
    inertia = np.zeros(n)
    gravity = np.zeros(n)
    stiffness = np.zeros(n)
    sigma_max = 0.0
    lambda_m = 0.0
    eye = GRAVITY_STEP * np.eye(n)
    for q in workspace_sample(arm, seed=seed):
        mass = arm.mass_matrix(q)
        inertia = np.maximum(inertia, np.diag(mass))
        g = arm.gravity_torque(q)
        gravity = np.maximum(gravity, np.abs(g))
        dg = np.array([(arm.gravity_torque(q + eye[k]) - g) / GRAVITY_STEP for k in range(n)]).T
        stiffness = np.maximum(stiffness, np.abs(dg).sum(axis=1))
        jacobian = arm.jacobian(q)
        sigma_max = max(sigma_max, float(np.linalg.norm(jacobian, 2)))
        lambda_m = max(lambda_m, float(np.linalg.eigvalsh(jacobian @ mass @ jacobian.T).max()))
    return ArmBounds(inertia, gravity, stiffness, sigma_max, lambda_m)


def gravity_torque_bound(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """G_j = max |g_j(q)| over the seeded workspace sample [N·m or N], shape (n,)."""
    sample = workspace_sample(arm, seed=seed)
    return np.asarray(np.max(np.abs([arm.gravity_torque(q) for q in sample]), axis=0))


def joint_inertia_bound(arm: ArmModel, seed: int = 0) -> np.ndarray:
    """M̄_j = max M_jj(q) over the seeded workspace sample [kg·m² or kg], shape (n,)."""
    sample = workspace_sample(arm, seed=seed)
    return np.asarray(np.max([np.diag(arm.mass_matrix(q)) for q in sample], axis=0))


def gravity_stiffness_at(arm: ArmModel, q: np.ndarray) -> np.ndarray:
    """∂g/∂q (n, n) at q by forward differences."""
    g = arm.gravity_torque(q)
    eye = GRAVITY_STEP * np.eye(arm.n)
    return np.array([(arm.gravity_torque(q + eye[k]) - g) / GRAVITY_STEP for k in range(arm.n)]).T
