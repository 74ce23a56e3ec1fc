r"""Armature-controlled DC motors driving the joints: the actuator loop of the RLED plant.

Each joint k is driven by a motor whose armature current :math:`I_k` obeys (paper eq. 5)

.. math::

    L_k \dot I_k + R_k I_k + K_{E,k} \dot q_k = u_k, \qquad \tau_k = K_{N,k} I_k,

with :math:`L, R, K_E, K_N` positive diagonal matrices. :class:`Actuators` holds their
diagonals; it is an immutable description (the per-step work is done by
:class:`rled_control.plant.rled_plant.RLEDPlant`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rled_control.errors import InvalidParameterError

__all__ = ["Actuators"]

_FIELDS = ("inductance", "resistance", "back_emf", "torque_constant")


def _as_vector(name: str, value: Any, allow_inf: bool = False) -> np.ndarray:
    """Convert a scalar or a 1-D sequence to a float array, checking it is positive."""
    try:
        if isinstance(value, str | bytes):
            raise TypeError("a string is not a number")
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidParameterError(
            name, value, "must be a positive number or a 1-D sequence of positive numbers"
        ) from exc
    if array.ndim > 1:
        raise InvalidParameterError(
            name, value, f"must be a scalar or a 1-D sequence, got shape {array.shape}"
        )
    if array.size == 0:
        raise InvalidParameterError(name, value, "must not be empty (one value per joint)")
    finite = np.isfinite(array) | (allow_inf & np.isposinf(array))
    if not (np.all(finite) and np.all(array > 0.0)):
        valid = "positive (> 0) and not NaN" if allow_inf else "positive (> 0) and finite"
        raise InvalidParameterError(name, value, f"every entry must be {valid}")
    return array


@dataclass(frozen=True, eq=False)
class Actuators:
    """Diagonal actuator parameters of an n-joint RLED arm (paper eq. 5).

    Each field accepts a scalar or a sequence of length n; scalars are broadcast to the
    common length of the sequence fields (at least one field must be a sequence; use
    :meth:`uniform` when every joint has the same motor). After construction every field
    is a read-only float array of shape (n,).

    Attributes:
        inductance: armature inductances, diagonal of :math:`L`.  # [H]
        resistance: armature resistances, diagonal of :math:`R`.  # [Ω]
        back_emf: back-EMF constants, diagonal of :math:`K_E`.  # [V·s/rad]
        torque_constant: torque constants, diagonal of :math:`K_N`.  # [N·m/A]
        voltage_limit: optional symmetric bound on the armature voltage, applied by
            :meth:`clip_voltage` (``+inf`` entries mean unlimited); ``None`` for no limit.
            # [V]
        rated_current: optional continuous current rating of each motor; informational (a
            run reports a current above it), the plant does not enforce it.  # [A]

    Raises:
        InvalidParameterError: a value is not positive and finite (``voltage_limit`` may be
            ``+inf``), is not a scalar or 1-D, or the sequence lengths differ.
    """

    inductance: np.ndarray  # [H]
    resistance: np.ndarray  # [Ω]
    back_emf: np.ndarray  # [V·s/rad]
    torque_constant: np.ndarray  # [N·m/A]
    voltage_limit: np.ndarray | None = None  # [V]
    rated_current: np.ndarray | None = None  # [A]

    def __post_init__(self) -> None:
        values = {name: _as_vector(name, getattr(self, name)) for name in _FIELDS}
        for optional in ("voltage_limit", "rated_current"):
            if getattr(self, optional) is not None:
                values[optional] = _as_vector(optional, getattr(self, optional), allow_inf=True)
        lengths = {name: v.size for name, v in values.items() if v.ndim == 1}
        if not lengths:
            raise InvalidParameterError(
                "inductance",
                self.inductance,
                "every actuator parameter is a scalar, so the number of joints is unknown: "
                "give at least one field as a sequence of length n, or use "
                "Actuators.uniform(n, ...)",
            )
        # The most common length is taken as n, so the error names the odd field out.
        n = Counter(lengths.values()).most_common(1)[0][0]
        for name, size in lengths.items():
            if size != n:
                raise InvalidParameterError(
                    name,
                    getattr(self, name),
                    f"has {size} entries but other fields have {n} "
                    f"(lengths: {lengths}); give one value per joint or a scalar",
                )
        for name, v in values.items():
            vector = np.full(n, float(v)) if v.ndim == 0 else v
            vector.setflags(write=False)
            object.__setattr__(self, name, vector)

    @classmethod
    def uniform(
        cls,
        n: int,
        inductance: float | ArrayLike,
        resistance: float | ArrayLike,
        back_emf: float | ArrayLike,
        torque_constant: float | ArrayLike,
        voltage_limit: float | ArrayLike | None = None,
        rated_current: float | ArrayLike | None = None,
    ) -> Actuators:
        """Actuators for n joints, broadcasting scalar parameters to every joint.

        Args:
            n: number of joints (>= 1).
            inductance: [H] scalar or (n,).
            resistance: [Ω] scalar or (n,).
            back_emf: [V·s/rad] scalar or (n,).
            torque_constant: [N·m/A] scalar or (n,).
            voltage_limit: [V] scalar, (n,) or ``None``.
            rated_current: [A] scalar, (n,) or ``None``.

        Returns:
            The validated :class:`Actuators` with fields of shape (n,).

        Raises:
            InvalidParameterError: ``n`` is not a positive integer, or a parameter is invalid
                or has a length other than n.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidParameterError("n", n, "must be a positive integer (number of joints)")
        given: dict[str, Any] = {
            "inductance": inductance,
            "resistance": resistance,
            "back_emf": back_emf,
            "torque_constant": torque_constant,
        }
        if voltage_limit is not None:
            given["voltage_limit"] = voltage_limit
        if rated_current is not None:
            given["rated_current"] = rated_current
        broadcast: dict[str, Any] = {}
        for name, value in given.items():
            vector = _as_vector(name, value, allow_inf=name in ("voltage_limit", "rated_current"))
            if vector.ndim == 1 and vector.size != n:
                raise InvalidParameterError(
                    name, value, f"has {vector.size} entries, expected n = {n} or a scalar"
                )
            broadcast[name] = np.broadcast_to(vector, (n,)).copy()
        return cls(**broadcast)

    @property
    def n(self) -> int:
        """Number of joints (actuators)."""
        return int(self.inductance.size)

    def clip_voltage(self, u: ArrayLike) -> np.ndarray:
        r"""Saturate armature voltages to the symmetric limit.

        .. math::

            u_k \mapsto \min(\max(u_k, -\bar u_k), \bar u_k)

        Args:
            u: voltages, shape (n,).  # [V]

        Returns:
            A new float array (n,): ``u`` clipped to ``±voltage_limit``, or a copy of ``u``
            when ``voltage_limit`` is ``None``.

        Raises:
            InvalidParameterError: ``u`` does not have shape (n,).
        """
        voltage = np.array(u, dtype=float)
        if voltage.shape != (self.n,):
            raise InvalidParameterError(
                "u", u, f"voltage must have shape ({self.n},), got {voltage.shape}"
            )
        if self.voltage_limit is None:
            return voltage
        return np.clip(voltage, -self.voltage_limit, self.voltage_limit)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Actuators):
            return NotImplemented
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if (a is None) != (b is None):
                return False
            if a is not None and not np.array_equal(a, b):
                return False
        return True

    def __hash__(self) -> int:
        return hash(
            tuple(
                None if getattr(self, f.name) is None else getattr(self, f.name).tobytes()
                for f in fields(self)
            )
        )
