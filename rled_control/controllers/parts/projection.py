"""Projection operators that keep adaptive estimates in their bounds (eqs. 14 and 15).

The adaptation laws (12) and (13) multiply their raw rate by a diagonal projection operator Φ
that zeroes a component exactly when the estimate sits on (or beyond) a bound and the raw rate
would push it further out. Inside the bounds the rate passes through unchanged, so the
Lyapunov argument of the paper (its inequalities (30)-(31)) is unaffected [Ioannou & Sun].

Both functions return the projected rate Φ · rate; they never modify their inputs. A positive
diagonal gain (L₁, L₂) does not change the sign of a component, so applying Φ to the
gain-scaled rate is the same as the paper's Φ L Yᵀs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def project_kinematic(
    theta: ArrayLike, rate: ArrayLike, lower: ArrayLike, upper: ArrayLike
) -> FloatArray:
    r"""Φ₁ of eq. (14): the box projection of a kinematic-parameter rate.

    .. math::

        (\Phi_1 r)_i = \begin{cases}
            0 & \hat\theta_i \ge \theta_{i,\max} \text{ and } r_i \ge 0 \\
            0 & \hat\theta_i \le \theta_{i,\min} \text{ and } r_i \le 0 \\
            r_i & \text{otherwise}
        \end{cases}

    Args:
        theta: current estimate θ̂_J (l,).
        rate: raw rate L₁ Y_Jᵀ s(e) (l,).
        lower: θ_min (l,) or scalar.
        upper: θ_max (l,) or scalar.

    Returns:
        The projected rate (l,), a new array.
    """
    theta_arr = np.asarray(theta, dtype=float)
    rate_arr = np.asarray(rate, dtype=float)
    blocked = ((theta_arr >= upper) & (rate_arr >= 0.0)) | (
        (theta_arr <= lower) & (rate_arr <= 0.0)
    )
    return np.where(blocked, 0.0, rate_arr)


def project_positive(theta: ArrayLike, rate: ArrayLike, lower: ArrayLike) -> FloatArray:
    r"""Φ₂ of eq. (15): keep an estimate (the diagonal θ̂_K of K̂_N) above ``lower``.

    .. math::

        (\Phi_2 r)_i = \begin{cases}
            0 & \hat\theta_{K,i} \le \theta_{K,\min} \text{ and } r_i \le 0 \\
            r_i & \text{otherwise}
        \end{cases}

    The paper uses the bound 0; a small positive ``lower`` keeps K̂_N invertible (eq. 9).

    Args:
        theta: current estimate θ̂_K (n,).
        rate: raw rate −L₂ Q Ĵᵀ s(e) (n,).
        lower: the lower bound θ_K,min (> 0), scalar or (n,).

    Returns:
        The projected rate (n,), a new array.
    """
    theta_arr = np.asarray(theta, dtype=float)
    rate_arr = np.asarray(rate, dtype=float)
    return np.where((theta_arr <= lower) & (rate_arr <= 0.0), 0.0, rate_arr)
