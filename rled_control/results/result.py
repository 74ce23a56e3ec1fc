"""The record of one closed-loop simulation: time series, estimates, run record, summary, I/O.

A :class:`SimulationResult` is immutable (its arrays are read-only). It stores what a plot,
a replay or a regression check needs: the plant's true state (q, q̇, I) and task position,
the controller's desired current and voltage, the controller's adaptive estimates (whatever
the controller describes in its :attr:`~rled_control.controllers.base.Controller.estimate_info`),
and the typed :class:`~rled_control.results.record.RunRecord` of what was run (arm, motors, damping,
controller and its settings, solver settings, target, q(0), horizon, the scenario YAML when
there is one).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from rled_control.controllers.base import EstimateInfo
from rled_control.errors import InvalidParameterError
from rled_control.plant.camera import CameraFrames
from rled_control.results.divergence import STOP_KINDS as STOP_KINDS  # re-exported
from rled_control.results.divergence import Divergence
from rled_control.results.record import RunRecord
from rled_control.results.result_file import (
    SERIES,
    ResultFileError,
    ResultNotFoundError,
    load_result,
    save_result,
    to_jsonable,
)

__all__ = ["Divergence", "ResultFileError", "ResultNotFoundError", "SimulationResult"]

#: the time-series fields, (N,) for t and (N, ·) for the others
_SERIES = SERIES


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of a closed-loop run (N output samples).

    An estimate's series is also an attribute of its name: ``result.theta_K`` is
    ``result.estimates["theta_K"]``.

    Attributes:
        t: output times (N,). [s]
        q: joint positions (N, n). [rad] or [m]
        qd: joint velocities (N, n). [rad/s] or [m/s]
        I: armature currents (N, n). [A]
        I_d: desired currents (N, n). [A]
        u: applied armature voltages (after any voltage limit) (N, n). [V]
        X: true task position (N, m). [m]
        e: true task error X − X_d (N, m). [m]
        estimates: each recorded estimate's series (N, size), by its name (the names and
            units are in ``record.controller.estimates``).
        record: what was run (:class:`~rled_control.results.record.RunRecord`).
        metadata: the caller's own JSON-able notes (``run_closed_loop(metadata=...)``).
        truncated: True for a partial record (the run diverged, stalled or was
            interrupted; see :attr:`divergence`).
        wall_time: wall-clock duration of the run. [s]
        divergence: where and why a truncated run stopped, or ``None``.
        final_controller_state: the controller state at the last sample (state_size,), from
            which a run continues this one
            (``run_closed_loop(..., controller_state0=...)``); ``None`` for an empty record.
        camera_frames: the frames the camera exposed (``settings.camera``), or ``None``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    I: np.ndarray  # noqa: E741 (paper symbol)
    I_d: np.ndarray
    u: np.ndarray
    X: np.ndarray
    e: np.ndarray
    estimates: Mapping[str, np.ndarray]
    record: RunRecord
    metadata: dict[str, Any] = field(default_factory=dict)
    truncated: bool = False
    wall_time: float | None = None
    divergence: Divergence | None = None
    final_controller_state: np.ndarray | None = None
    camera_frames: CameraFrames | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1:
            raise InvalidParameterError("t", self.t, "must be 1-D")
        count = t.shape[0]

        def series(name: str, value: Any, columns: int | None = None) -> np.ndarray:
            array = np.array(value, dtype=float)
            if name != "t" and (array.ndim != 2 or array.shape[0] != count):
                raise InvalidParameterError(
                    name, array.shape, f"must be 2-D with {count} rows (one per output time)"
                )
            if columns is not None and array.shape[1] != columns:
                raise InvalidParameterError(
                    name, array.shape, f"must have {columns} columns (the estimate's size)"
                )
            array.setflags(write=False)
            return array

        for name in _SERIES:
            object.__setattr__(self, name, series(name, getattr(self, name)))
        infos = self.record.controller.estimates
        names = [info.name for info in infos]
        if sorted(self.estimates) != sorted(names):
            raise InvalidParameterError(
                "estimates",
                sorted(self.estimates),
                f"must be the controller's estimates {names} (record.controller.estimates)",
            )
        estimates = {
            info.name: series(info.name, self.estimates[info.name], info.size) for info in infos
        }
        object.__setattr__(self, "estimates", MappingProxyType(estimates))
        object.__setattr__(self, "metadata", to_jsonable(dict(self.metadata)))
        object.__setattr__(self, "truncated", bool(self.truncated))
        if self.wall_time is not None:
            object.__setattr__(self, "wall_time", float(self.wall_time))
        if self.final_controller_state is not None:
            state = np.array(self.final_controller_state, dtype=float)
            if state.ndim != 1:
                raise InvalidParameterError(
                    "final_controller_state", state.shape, "must be 1-D (state_size,)"
                )
            state.setflags(write=False)
            object.__setattr__(self, "final_controller_state", state)
        if self.camera_frames is not None and not isinstance(self.camera_frames, CameraFrames):
            raise InvalidParameterError(
                "camera_frames",
                self.camera_frames,
                "must be a rled_control.plant.camera.CameraFrames",
            )

    def __getattr__(self, name: str) -> np.ndarray:
        """An estimate's series by its name (``result.theta_J``)."""
        estimates = self.__dict__.get("estimates")
        if estimates is not None and name in estimates:
            return estimates[name]
        known = [] if estimates is None else sorted(estimates)
        raise AttributeError(
            f"{type(self).__name__!r} has no attribute {name!r} (this run's estimates: {known})"
        )

    # ------------------------------------------------------------------------------ derived

    @property
    def X_d(self) -> np.ndarray:  # noqa: N802 (paper symbol)
        """The target (m,) [m]."""
        return np.array(self.record.target)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints (n,)."""
        return self.record.arm.joint_names

    @property
    def task_axes(self) -> str:
        """The task axes, e.g. ``"xy"``."""
        return self.record.arm.task_axes

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the kinematic parameters θ_J the estimates refer to (empty: none)."""
        return self.record.controller.parameter_names

    @property
    def estimate_info(self) -> tuple[EstimateInfo, ...]:
        """The descriptions of :attr:`estimates` (names, symbols, units, bounds, ...)."""
        return self.record.controller.estimates

    @property
    def interrupted(self) -> bool:
        """Whether the run was stopped by an interrupt (:attr:`Divergence.kind`)."""
        return self.divergence is not None and self.divergence.kind == "interrupted"

    @property
    def current_error(self) -> np.ndarray:
        """The current tracking error Ĩ = I − I_d (N, n) [A]."""
        return self.I - self.I_d

    @property
    def error_norm(self) -> np.ndarray:
        """The error norm ‖e(t)‖ (N,) [m]."""
        with np.errstate(over="ignore", invalid="ignore"):
            return np.linalg.norm(self.e, axis=1)

    def settling_time(self, tolerance: float = 1e-3) -> float | None:
        """The first time after which ‖e‖ stays within ``tolerance`` [m] to the end.

        Returns:
            That time [s], or None if ‖e‖ exceeds the tolerance at the last sample.
        """
        outside = np.flatnonzero(self.error_norm > tolerance)
        if outside.size == 0:
            return float(self.t[0]) if self.t.size else None
        last = int(outside[-1])
        if last == self.t.size - 1:
            return None
        return float(self.t[last + 1])

    def in_bounds(self, name: str, tolerance: float = 1e-9) -> bool | None:
        """Whether estimate ``name`` stayed within the bounds its law keeps it in.

        Returns:
            None for an estimate the law does not bound (or an empty record).

        Raises:
            KeyError: no estimate of that name.
        """
        info = self.record.controller.estimate(name)
        values = self.estimates[name]
        if not info.bounded or values.size == 0:
            return None
        lo = np.full(info.size, -np.inf) if info.lower is None else np.array(info.lower)
        hi = np.full(info.size, np.inf) if info.upper is None else np.array(info.upper)
        width = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        slack = tolerance * np.maximum(1.0, np.abs(width))
        return bool(np.all(values >= lo - slack) and np.all(values <= hi + slack))

    def summary(self, tolerance: float = 1e-3, *, collisions: bool = False) -> dict[str, Any]:
        """Key figures of the run (JSON-able). Deprecated: use :func:`rled_control.summarize`.

        ``summarize(result, tolerance, collisions=collisions).to_dict()``
        (:func:`rled_control.results.summary.summarize`) gives the same keys and more, as a
        typed :class:`~rled_control.results.summary.RunSummary` first.
        """
        import warnings

        from rled_control.results.summary import summarize

        warnings.warn(
            "SimulationResult.summary() is deprecated: use rled_control.summarize(result)"
            " (rled_control.results.summary), and .to_dict() for the JSON form",
            DeprecationWarning,
            stacklevel=2,
        )
        return summarize(self, tolerance, collisions=collisions).to_dict()

    def joint_limit_violations(self) -> dict[str, float]:
        """Joints that left their URDF limits during the run, with the largest excursion.

        Returns:
            ``{joint name: largest distance beyond its limit}`` [rad or m], empty when every
            joint stayed inside (or the record is empty).
        """
        if self.t.size == 0:
            return {}
        low = np.array(self.record.arm.lower_limits, dtype=float)
        high = np.array(self.record.arm.upper_limits, dtype=float)
        excess = np.maximum(np.max(low - self.q, axis=0), np.max(self.q - high, axis=0))
        return {
            name: float(value)
            for name, value in zip(self.joint_names, excess, strict=True)
            if value > 0.0
        }

    # ---------------------------------------------------------------------------------- I/O

    def save(self, path: str | Path) -> Path:
        """Write the result to a compressed ``.npz`` (the record as a JSON string inside).

        The archive is written to a temporary file beside ``path`` and renamed onto it, so
        an interrupted save never leaves a truncated file.

        Args:
            path: file name; ``.npz`` is appended when missing.

        Returns:
            The path written.
        """
        return save_result(self, path)

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        Only plain numeric and text arrays are read: a file holding pickled Python objects
        is refused, never unpickled. Every member's size is checked before it is inflated
        (:mod:`rled_control.results.archive_sizes`): against its own header, and against what the
        run record says the run could have recorded, so a "zip bomb" is refused unread.

        Raises:
            ResultNotFoundError: no such file (a ``FileNotFoundError``).
            ResultFileError: the path is a folder, or the file is not a result file (not an
                ``.npz`` archive, cut short, pickled objects, no format marker, a missing,
                unreadable or inconsistent field, a member larger than its header or than
                its run could have recorded), or it is of an older format (the message
                says how to rewrite it).
        """
        return load_result(cls, path)

    def __repr__(self) -> str:
        span = f"t = [{self.t[0]:.4g}, {self.t[-1]:.4g}] s" if self.t.size else "empty"
        return (
            f"SimulationResult({self.t.size} samples, {span}, n={self.q.shape[1]}, "
            f"task_axes={self.task_axes!r}, controller={self.record.controller.type!r}, "
            f"truncated={self.truncated})"
        )
