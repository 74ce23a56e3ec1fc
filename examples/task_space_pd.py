r"""A task-space PD on the *estimated* Jacobian, then the toolkit's PI current loop.

.. math::

    \tau_d = -\hat J^T(q)\, K_p\, s(e) - K_d\,\dot q - K_i z, \qquad \dot z = \hat J^T(q)\, s(e),
    \qquad I_d = \hat K_N^{-1} \tau_d

with :math:`\hat J = J(q, \hat\theta_J)` and :math:`e = X - X_d`; the integral z holds the
arm up against gravity (the law knows no g(q)). Load it with ``--plugin examples/task_space_pd.py``.
"""

from typing import Literal

import numpy as np

import rled_control as rc


class TaskSpacePDGains(rc.ConfigSection):
    K_p: rc.TaskGain  # task stiffness [N/m]
    K_d: rc.JointGain  # joint damping [N·m·s/rad]
    K_i: rc.JointGain  # integral of the task pull [N·m/(m·s)]


class TaskSpacePDConfig(rc.CascadeSection):
    type: Literal["task_space_pd"] = "task_space_pd"
    gains: TaskSpacePDGains


class TaskSpacePD(rc.CascadeController):
    name = "task_space_pd"

    def initial_law_state(self):
        return np.zeros(self.n)  # z

    def law(self, measurement, z):
        jacobian, pull = self.jacobian(measurement.q), self.saturation.s(self.error(measurement))
        g = self.gains
        torque = -jacobian.T @ (g.K_p * pull) - g.K_d * measurement.qd - g.K_i * z
        return torque / self.theta_K, jacobian.T @ pull


def from_spid(spid):  # SP-ID: k_p + α·median(D) (D = K_v/Λ: v ≈ y/Λ), D/2, αK_I
    damping = spid.K_v / spid.Lambda
    return {
        "K_p": spid.k_p + spid.alpha * np.median(damping),
        "K_d": damping / 2,
        "K_i": spid.alpha * spid.K_I,
    }


rc.register_controller(
    rc.cascade_controller_type(
        TaskSpacePDConfig,
        TaskSpacePD,
        summary="task-space PD on the estimated Jacobian, "
        "then a PI current loop (examples/task_space_pd.py)",
        gains_from_spid=from_spid,
    )
)
