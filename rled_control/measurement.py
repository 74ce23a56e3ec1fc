"""What a controller may measure: the one value that crosses from the plant to a controller.

It lives below both :mod:`rled_control.plant` (which produces it) and
:mod:`rled_control.controllers` (which read it), so that no controller imports the plant.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["Measurement"]


class Measurement(NamedTuple):
    """Everything a controller may measure (paper, end of section II): X, q, q̇ and I.

    Attributes:
        X: task-space position of the tip on the arm's task axes, shape (m,).  # [m]
        q: joint positions, shape (n,).  # [rad] or [m]
        qd: joint velocities, shape (n,).  # [rad/s] or [m/s]
        I: armature currents, shape (n,).  # [A]
    """

    X: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    I: np.ndarray  # noqa: E741 (the paper's symbol for the currents)
