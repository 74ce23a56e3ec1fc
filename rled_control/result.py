"""The record of one closed-loop simulation: time series, estimates, metadata, summary, I/O.

A :class:`SimulationResult` is immutable (its arrays are read-only). It stores what a plot,
a replay or a regression check needs: the plant's true state (q, q̇, I) and task position,
the controller's desired current and voltage, the adaptive estimates, and JSON-able metadata
describing the arm and the run (URDF path, tip, task axes, package dirs, locked joints,
gravity, projection bounds, the scenario YAML when there is one, solver settings, wall time).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rled_control.errors import InvalidParameterError, RLEDControlError

__all__ = ["SimulationResult", "ResultFileError"]

#: the time-series fields, with their array rank
_SERIES = (
    "t",
    "q",
    "qd",
    "I",
    "I_d",
    "u",
    "X",
    "e",
    "theta_J",
    "theta_K",
    "theta_L",
    "theta_R",
    "theta_KE",
    "theta_KN_prime",
)

#: the time-series fields of a result, in order (public name)
SERIES = _SERIES

#: format marker written into every file
_FORMAT = "rled-control-result/1"


class ResultFileError(RLEDControlError, ValueError):
    """A file is not a saved :class:`SimulationResult` (or misses a field)."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"'{path}' is not a rled-control result file: {reason}")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    raise TypeError(f"metadata value {value!r} of type {type(value).__name__} is not JSON-able")


def to_jsonable(value: Any) -> Any:
    """Round-trip ``value`` through JSON (numpy arrays and Paths become lists and strings)."""
    return json.loads(json.dumps(value, default=_json_default))


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of a closed-loop run (N output samples).

    Attributes:
        t: output times (N,). [s]
        q: joint positions (N, n). [rad] or [m]
        qd: joint velocities (N, n). [rad/s] or [m/s]
        I: armature currents (N, n). [A]
        I_d: desired currents of eq. (9) (N, n). [A]
        u: applied armature voltages (after any voltage limit) (N, n). [V]
        X: true task position (N, m). [m]
        e: true task error X − X_d (N, m). [m]
        X_d: the target (m,). [m]
        theta_J: kinematic estimate θ̂_J (N, l). [m]
        theta_K: diagonal of K̂_N (N, n). [N·m/A]
        theta_L: diagonal of L̂ (N, n). [H]
        theta_R: diagonal of R̂ (N, n). [Ω]
        theta_KE: diagonal of K̂_E (N, n). [V·s/rad]
        theta_KN_prime: diagonal of K̂'_N (N, n). [N·m/A]
        parameter_names: names of θ_J (l,).
        joint_names: names of the joints (n,).
        task_axes: the task axes, e.g. ``"xy"``.
        metadata: JSON-able description of the arm and the run.
        truncated: True for a partial record (the run diverged; see
            ``metadata["divergence"]``).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    I: np.ndarray  # noqa: E741 (paper symbol)
    I_d: np.ndarray
    u: np.ndarray
    X: np.ndarray
    e: np.ndarray
    X_d: np.ndarray
    theta_J: np.ndarray
    theta_K: np.ndarray
    theta_L: np.ndarray
    theta_R: np.ndarray
    theta_KE: np.ndarray
    theta_KN_prime: np.ndarray
    parameter_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    task_axes: str
    metadata: dict[str, Any] = field(default_factory=dict)
    truncated: bool = False

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        if t.ndim != 1:
            raise InvalidParameterError("t", self.t, "must be 1-D")
        count = t.shape[0]
        for name in _SERIES:
            array = np.array(getattr(self, name), dtype=float)
            if name != "t" and (array.ndim != 2 or array.shape[0] != count):
                raise InvalidParameterError(
                    name, array.shape, f"must be 2-D with {count} rows (one per output time)"
                )
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        X_d = np.array(self.X_d, dtype=float)
        X_d.setflags(write=False)
        object.__setattr__(self, "X_d", X_d)
        object.__setattr__(self, "parameter_names", tuple(self.parameter_names))
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        object.__setattr__(self, "task_axes", str(self.task_axes))
        object.__setattr__(self, "metadata", to_jsonable(dict(self.metadata)))
        object.__setattr__(self, "truncated", bool(self.truncated))

    # ------------------------------------------------------------------------------ derived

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

    def theta_J_in_bounds(self, tolerance: float = 1e-9) -> bool | None:
        """Whether θ̂_J stayed within the bounds stored in the metadata (None if absent)."""
        lower = self.metadata.get("theta_J_min")
        upper = self.metadata.get("theta_J_max")
        if lower is None or upper is None or self.theta_J.shape[1] == 0:
            return None
        lo = np.asarray(lower, dtype=float)
        hi = np.asarray(upper, dtype=float)
        slack = tolerance * np.maximum(1.0, np.abs(np.where(np.isfinite(hi - lo), hi - lo, 1.0)))
        return bool(np.all(self.theta_J >= lo - slack) and np.all(self.theta_J <= hi + slack))

    def summary(self, tolerance: float = 1e-3) -> dict[str, Any]:
        """Key figures of the run (JSON-able).

        Args:
            tolerance: the error band for ``settling_time`` [m] (default 1 mm).

        Returns:
            ``final_error_norm`` [m], ``settling_time`` [s] (time to reach and stay within
            ``tolerance``; None if never), ``tolerance`` [m], ``peak_current`` max |I| [A],
            ``peak_voltage`` max |u| [V], ``rms_current_error`` RMS over time of ‖I − I_d‖
            [A], ``final_current_error`` ‖I − I_d‖ at the end [A], ``theta_J_in_bounds``
            (None without bounds in the metadata), ``theta_K_positive``, ``horizon`` (the
            requested horizon) and ``simulated_time`` [s], ``wall_time`` [s], ``truncated``,
            ``joint_limit_violations`` (see :meth:`joint_limit_violations`).
        """
        empty = self.t.size == 0
        with np.errstate(over="ignore", invalid="ignore"):  # a diverged record may be huge
            current_error = np.linalg.norm(self.current_error, axis=1)
            rms_current_error = math.sqrt(float(np.mean(current_error**2))) if not empty else None
        horizon = self.metadata.get("horizon")
        return {
            "final_error_norm": None if empty else float(self.error_norm[-1]),
            "settling_time": None if empty else self.settling_time(tolerance),
            "tolerance": float(tolerance),
            "peak_current": None if empty else float(np.max(np.abs(self.I))),
            "peak_voltage": None if empty else float(np.max(np.abs(self.u))),
            "rms_current_error": rms_current_error,
            "final_current_error": None if empty else float(current_error[-1]),
            "theta_J_in_bounds": self.theta_J_in_bounds(),
            "theta_K_positive": bool(np.all(self.theta_K > 0.0)),
            "horizon": None if horizon is None else float(horizon),
            "simulated_time": None if empty else float(self.t[-1]),
            "wall_time": self.metadata.get("wall_time"),
            "truncated": self.truncated,
            "joint_limit_violations": self.joint_limit_violations(),
        }

    def joint_limit_violations(self) -> dict[str, float] | None:
        """Joints that left their URDF limits during the run, with the largest excursion.

        Returns:
            ``{joint name: largest distance beyond its limit}`` [rad or m] (empty when every
            joint stayed inside), or ``None`` when the metadata carries no limits
            (``joint_lower_limits`` / ``joint_upper_limits``, ``None`` for no limit).
        """
        lower = self.metadata.get("joint_lower_limits")
        upper = self.metadata.get("joint_upper_limits")
        if lower is None or upper is None or self.t.size == 0:
            return None
        low = np.array([-np.inf if v is None else v for v in lower], dtype=float)
        high = np.array([np.inf if v is None else v for v in upper], dtype=float)
        excess = np.maximum(np.max(low - self.q, axis=0), np.max(self.q - high, axis=0))
        return {
            name: float(value)
            for name, value in zip(self.joint_names, excess, strict=True)
            if value > 0.0
        }

    # ---------------------------------------------------------------------------------- I/O

    def save(self, path: str | Path) -> Path:
        """Write the result to a compressed ``.npz`` (metadata as a JSON string inside).

        Args:
            path: file name; ``.npz`` is appended when missing.

        Returns:
            The path written.
        """
        target = Path(path)
        if target.suffix != ".npz":
            target = target.with_name(target.name + ".npz")
        target.parent.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, Any] = {name: getattr(self, name) for name in _SERIES}
        arrays["X_d"] = self.X_d
        arrays["format"] = np.array(_FORMAT)
        arrays["parameter_names"] = np.array(json.dumps(list(self.parameter_names)))
        arrays["joint_names"] = np.array(json.dumps(list(self.joint_names)))
        arrays["task_axes"] = np.array(self.task_axes)
        arrays["metadata"] = np.array(json.dumps(self.metadata, default=_json_default))
        arrays["truncated"] = np.array(self.truncated)
        with target.open("wb") as handle:
            np.savez_compressed(handle, **arrays)
        return target

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save`.

        Raises:
            FileNotFoundError: no such file.
            ResultFileError: the file is not a result file or misses a field.
        """
        source = Path(path)
        try:
            archive = np.load(source, allow_pickle=False)
        except (ValueError, OSError) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise ResultFileError(str(source), f"cannot be read as .npz ({exc})") from exc
        with archive:
            if "format" not in archive.files or str(archive["format"]) != _FORMAT:
                raise ResultFileError(str(source), f"missing format marker '{_FORMAT}'")
            missing = [
                name
                for name in (*_SERIES, "X_d", "parameter_names", "joint_names", "task_axes")
                if name not in archive.files
            ]
            if missing:
                raise ResultFileError(str(source), f"missing fields {missing}")
            values: dict[str, Any] = {name: archive[name] for name in _SERIES}
            values["X_d"] = archive["X_d"]
            values["parameter_names"] = tuple(json.loads(str(archive["parameter_names"])))
            values["joint_names"] = tuple(json.loads(str(archive["joint_names"])))
            values["task_axes"] = str(archive["task_axes"])
            values["metadata"] = json.loads(str(archive["metadata"]))
            values["truncated"] = bool(archive["truncated"])
        return cls(**values)

    def __repr__(self) -> str:
        span = f"t = [{self.t[0]:.4g}, {self.t[-1]:.4g}] s" if self.t.size else "empty"
        return (
            f"SimulationResult({self.t.size} samples, {span}, n={self.q.shape[1]}, "
            f"task_axes={self.task_axes!r}, truncated={self.truncated})"
        )
