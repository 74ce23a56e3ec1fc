r"""The tip a run's controller believes in, and how far it was from the true tip.

A controller with a kinematic estimate :math:`\hat\theta_J` (SP-ID, eq. 12) believes the tip
is at :math:`h(q, \hat\theta_J)`; the arm's tip is at :math:`X = h(q, \theta_J)`. Their
difference

.. math:: \varepsilon(t) = h(q(t), \hat\theta_J(t)) - X(t)

is what the composite kinematic term drives to zero (DESIGN.md section 5); with the paper's
law (12) alone it stops changing when the arm stops (29 mm at the end of the paper's case 1).
These functions compute it from a recorded run: the summary's ``final_believed_tip_error``,
the figure :func:`rled_control.results.figures.plot_believed_tip_error`, and the playback's magenta
marker (:mod:`rled_control.viz`) all come from here. X is the recorded, true task position
(not what a camera showed the controller), and θ̂_J is the recorded estimate (projected onto
its bounds, as the controller uses it).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rled_control.arm.model import ArmModel
    from rled_control.kinematics import KinematicRegressor
    from rled_control.results.result import SimulationResult

__all__ = ["KINEMATIC_ESTIMATE", "believed_regressor", "believed_tip_error"]

#: The name of the estimate whose kinematics the controller believes in.
KINEMATIC_ESTIMATE = "theta_J"


def believed_regressor(
    result: SimulationResult, arm: ArmModel | None = None
) -> KinematicRegressor | None:
    """The kinematic regressor whose parameters are the run's θ_J (``parameter_names``).

    Args:
        result: the run.
        arm: its arm, if at hand (else rebuilt from the record, :meth:`ArmRecord.load
            <rled_control.results.record.ArmRecord.load>`).

    Returns:
        The regressor, or ``None`` when the run's controller has no kinematic estimate.

    Raises:
        UrdfNotFoundError: no ``arm`` was given and the recorded URDF is gone.
    """
    from rled_control.kinematics import KinematicRegressor

    if KINEMATIC_ESTIMATE not in result.estimates:
        return None
    model = arm if arm is not None else result.record.arm.load()
    names = tuple(result.parameter_names)
    regressor = KinematicRegressor(model)
    if tuple(regressor.names) != names:
        regressor = KinematicRegressor(model, parameters=names)
    return regressor


def believed_tip_error(
    result: SimulationResult, arm: ArmModel | None = None, samples: slice = slice(None)
) -> np.ndarray | None:
    r"""The believed tip's error :math:`\varepsilon = h(q, \hat\theta_J) - X` along a run.

    Args:
        result: the run.
        arm: its arm, if at hand (else rebuilt from the record).
        samples: which recorded samples (default all; ``slice(-1, None)``: the last).

    Returns:
        ε at those samples (N, m) [m], or ``None`` when the run's controller has no
        kinematic estimate.

    Raises:
        UrdfNotFoundError: no ``arm`` was given and the recorded URDF is gone.
    """
    regressor = believed_regressor(result, arm)
    if regressor is None:
        return None
    q, theta = result.q[samples], result.estimates[KINEMATIC_ESTIMATE][samples]
    X = result.X[samples]  # noqa: N806 (paper symbol)
    believed = np.array(
        [regressor.position(q_k, theta_k) for q_k, theta_k in zip(q, theta, strict=True)]
    )
    return np.asarray(believed.reshape(X.shape) - X)
