"""How a closed-loop run stops before its horizon, inside the simulation's loops.

Internal signals, raised from inside a mode's loop (Python or compiled) and turned by
:func:`rled_control.simulation.run.run_closed_loop` into the public errors, each with the record
up to then: :class:`Diverged` → :class:`~rled_control.errors.SimulationDivergedError`,
:class:`Stalled` → :class:`~rled_control.errors.SimulationStalledError`, :class:`Interrupted`
→ :class:`~rled_control.errors.SimulationInterruptedError`. :func:`check_state` is the
divergence test both loops apply.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Diverged", "Interrupted", "Stalled", "check_state", "interruption_reason"]


class Stalled(Exception):
    """Internal: the solver ran past its evaluation or wall-time budget."""

    def __init__(self, t: float, state: np.ndarray, reason: str) -> None:
        self.t = t
        self.state = state
        self.reason = reason


class Diverged(Exception):
    """Internal: a state out of bounds, or a non-finite derivative (from the right-hand side)."""

    def __init__(self, t: float, state: np.ndarray, reason: str) -> None:
        self.t = t
        self.state = state
        self.reason = reason


class Interrupted(Exception):
    """Internal: a KeyboardInterrupt (its ``__cause__``) caught in a mode's loop."""

    def __init__(self, t: float, state: np.ndarray) -> None:
        self.t = t
        self.state = state


def interruption_reason(interrupt: BaseException | None) -> str:
    """The :class:`~.results.result.Divergence` reason of a run stopped by ``interrupt``.

    It starts with ``"interrupted"`` (what :attr:`Divergence.kind` reads): the interrupt's own
    message when it is one (``"interrupted by SIGTERM"``), else ``"interrupted
    (KeyboardInterrupt)"``.
    """
    message = str(interrupt) if interrupt is not None else ""
    return message if message.startswith("interrupted") else "interrupted (KeyboardInterrupt)"


def check_state(
    t: float, state: np.ndarray, n: int, max_state: float, max_joint_velocity: float
) -> None:
    """Raise :class:`Diverged` when ``state`` has a non-finite entry or one out of bounds.

    Args:
        t: the state's time. [s]
        state: the closed-loop state (plant ``[q, q̇, I]`` first, then the controller's).
        n: the number of joints.
        max_state: bound on every |entry|.
        max_joint_velocity: bound on every |q̇|. [rad/s]
    """
    peak = float(np.max(np.abs(state)))
    if not math.isfinite(peak):
        raise Diverged(t, state.copy(), "non-finite state")
    if peak > max_state:
        raise Diverged(t, state.copy(), f"|state| = {peak:.3g} exceeds max_state = {max_state:g}")
    velocity = float(np.max(np.abs(state[n : 2 * n])))
    if velocity > max_joint_velocity:
        raise Diverged(
            t,
            state.copy(),
            f"|qd| = {velocity:.3g} rad/s exceeds max_joint_velocity = {max_joint_velocity:g}",
        )
