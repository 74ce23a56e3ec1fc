"""How a run ended early: :class:`Divergence` (where and why), and the kinds of early stop."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["STOP_KINDS", "Divergence"]


#: the kinds of early stop a :class:`Divergence` reason can begin with (else ``"diverged"``)
STOP_KINDS = ("stalled", "interrupted")


@dataclass(frozen=True)
class Divergence:
    """Where and why a run stopped early.

    A divergence (:class:`~rled_control.errors.SimulationDivergedError`), a stalled solver
    (:class:`~rled_control.errors.SimulationStalledError`, reason ``"stalled: ..."``) or an
    interrupt (:class:`~rled_control.errors.SimulationInterruptedError`, reason
    ``"interrupted ..."``); :attr:`kind` says which.

    Attributes:
        time: simulated time of the detection (of an interrupt: the time the run had
            reached). [s]
        reason: what was detected (non-finite state, a bound exceeded, a solver failure, a
            stall, an interrupt).
    """

    time: float
    reason: str

    @property
    def kind(self) -> str:
        """``"stalled"``, ``"interrupted"`` (the reason's first word) or ``"diverged"``."""
        for kind in STOP_KINDS:
            if self.reason.startswith(kind):
                return kind
        return "diverged"
