r"""Physical consistency of the links' inertias written in a URDF, warned about on loading.

The inertia tensor of a rigid body about its centre of mass, in principal axes
:math:`(e_1, e_2, e_3)` with coordinates :math:`(r_1, r_2, r_3)`, has the principal moments

.. math::

    I_1 = \int \rho\,(r_2^2 + r_3^2)\,dV, \quad I_2 = \int \rho\,(r_1^2 + r_3^2)\,dV, \quad
    I_3 = \int \rho\,(r_1^2 + r_2^2)\,dV,

so that, with :math:`I_1 \le I_2 \le I_3`,

.. math::

    I_1 + I_2 - I_3 = 2 \int \rho\, r_3^2\, dV \ge 0 \qquad \text{(triangle inequality)},

with equality only for a flat body, and :math:`I_1 > 0` (the tensor is positive definite)
unless the mass lies on a line (a rod or a point). A tensor that violates the triangle
inequality belongs to no rigid body; one that is not positive definite is an idealisation
that gives no inertia about one axis. URDFs of both kinds are common (CAD exports with a
wrong sign or frame, hand-written placeholders), so loading does not refuse them:
:func:`warn_about_inertias` issues one :class:`~rled_control.errors.InertiaWarning` per
offending link, listing what is wrong, and the dynamics use the values as written.

Tolerances, both relative to the largest principal moment :math:`I_3`: the triangle
inequality fails when :math:`I_1 + I_2 - I_3 < -10^{-4} I_3` (:data:`TRIANGLE_TOLERANCE`):
entries written with five significant digits are each off by up to 5e-5 relative, so a flat
body (equality) written that way can come out up to about 1e-4 :math:`I_3` on the wrong
side, and anything beyond is in the file, not in its rounding. The tensor is not positive
definite when :math:`I_1 \le 10^{-12} I_3` (:data:`ZERO_TOLERANCE`, far above the
eigen-solver's round-off of about 1e-16 and far below any moment written on purpose: the
paper's slender links have :math:`I_1 / I_3 \approx 4 \cdot 10^{-6}`), or when all moments
are zero with a positive mass (a point mass). The xArm6 of pybullet's data set misses the
triangle inequality by 0.7 % (link 2) and 13 % (link 3).

A link whose mass and six entries are all zero is a frame, not a body (``tool0``-like links
written with an empty ``<inertial>``), and is not checked.
"""

from __future__ import annotations

import sys
import warnings
from dataclasses import dataclass

import numpy as np

from rled_control.arm.urdf import UrdfDescription, UrdfInertial
from rled_control.errors import InertiaWarning

#: Relative tolerance of the triangle inequality, in units of the largest moment [-].
TRIANGLE_TOLERANCE = 1e-4
#: A principal moment at most this fraction of the largest one is zero [-].
ZERO_TOLERANCE = 1e-12


@dataclass(frozen=True)
class InertiaProblem:
    """A link whose ``<inertial>`` tensor is not that of a rigid body.

    Attributes:
        link: the link's name.
        mass: its mass [kg].
        inertia: ``(ixx, ixy, ixz, iyy, iyz, izz)`` as written [kg·m²].
        principal_moments: eigenvalues of the tensor, ascending [kg·m²].
        problems: what is wrong, one sentence each.
    """

    link: str
    mass: float
    inertia: tuple[float, float, float, float, float, float]
    principal_moments: tuple[float, float, float]
    problems: tuple[str, ...]


def _problems(moments: tuple[float, float, float]) -> tuple[str, ...]:
    smallest, middle, largest = moments
    listing = f"principal moments ({smallest:.6g}, {middle:.6g}, {largest:.6g}) kg·m²"
    problems = []
    if smallest < -ZERO_TOLERANCE * abs(largest):
        problems.append(f"not positive definite: {listing}, one negative")
    elif largest <= 0.0:
        problems.append(f"not positive definite: {listing} (a point mass)")
    elif smallest <= ZERO_TOLERANCE * largest:
        problems.append(
            f"not positive definite: {listing}, the smallest zero (a rod: no inertia about "
            "its axis)"
        )
    if smallest + middle - largest < -TRIANGLE_TOLERANCE * abs(largest):
        short = (
            f"short by {(largest - smallest - middle) / largest:.2%} of the largest moment; "
            if largest > 0.0
            else ""
        )
        problems.append(
            f"violates the triangle inequality: {smallest:.6g} + {middle:.6g} < {largest:.6g} "
            f"kg·m² ({short}no rigid body has such an inertia)"
        )
    return tuple(problems)


def check_inertial(link: str, inertial: UrdfInertial) -> InertiaProblem | None:
    """The problems of one link's ``<inertial>``, or ``None`` when it is a rigid body's.

    See the module docstring for the tests and their tolerance.
    """
    entries = (
        inertial.ixx,
        inertial.ixy,
        inertial.ixz,
        inertial.iyy,
        inertial.iyz,
        inertial.izz,
    )
    if inertial.mass == 0.0 and not any(entries):
        return None
    eigenvalues = np.linalg.eigvalsh(np.array(inertial.inertia_matrix()))
    moments = (float(eigenvalues[0]), float(eigenvalues[1]), float(eigenvalues[2]))
    problems = _problems(moments)
    if not problems:
        return None
    return InertiaProblem(link, inertial.mass, entries, moments, problems)


def inertia_problems(description: UrdfDescription) -> tuple[InertiaProblem, ...]:
    """Every link of a URDF whose ``<inertial>`` tensor is not that of a rigid body, in order."""
    problems = (check_inertial(link, inertial) for link, inertial in description.inertials.items())
    return tuple(problem for problem in problems if problem is not None)


def _caller_stacklevel() -> int:
    """``stacklevel`` that makes a warning issued here name the first caller outside the package."""
    level = 1
    frame = sys._getframe(1)  # the function that issues the warning
    while frame is not None:
        module = str(frame.f_globals.get("__name__", ""))
        if module != "rled_control" and not module.startswith("rled_control."):
            break
        frame = frame.f_back  # type: ignore[assignment]
        level += 1
    return level


def warn_about_inertias(description: UrdfDescription, source: str) -> tuple[InertiaProblem, ...]:
    """Issue one :class:`~rled_control.errors.InertiaWarning` per link with a problem.

    The warning names the link, its mass, its six entries as written, its principal moments
    and each problem; it points at the first caller outside rled-control.

    Returns:
        The problems warned about (:func:`inertia_problems`).
    """
    problems = inertia_problems(description)
    if problems:
        stacklevel = _caller_stacklevel()
        for problem in problems:
            warnings.warn(
                InertiaWarning(
                    source,
                    problem.link,
                    problem.mass,
                    problem.inertia,
                    problem.principal_moments,
                    problem.problems,
                ),
                stacklevel=stacklevel,
            )
    return problems
